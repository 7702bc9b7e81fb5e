// Group-sequential tests with an alpha-spending function (Lan & DeMets 1983):
// the two-sided boundaries of K looks at information fractions t_1 < ... <
// t_K = 1 that spend exactly alpha(t_k) - alpha(t_{k-1}) of the type I error at
// look k, the stage-wise adjusted p of a stop, and the conditional power that
// the futility rule reads. The statistic is a z-score on the Brownian-motion
// scale: Z_k = S_k / sqrt(t_k) with independent increments of S. Boundaries
// come from numerical integration of S over the continuation region
// (Armitage, McPherson & Rowe 1969), not from tables. Every function is pure
// and thread-safe.
#pragma once

#include <string>
#include <vector>

namespace tom::coord {

enum class Spending {
  kOBrienFleming,  // 2 - 2 Phi(z_{1-alpha/2} / sqrt(t)): almost nothing early
  kPocock,         // alpha ln(1 + (e - 1) t): evenly spread
};
// "obrien-fleming" / "pocock"; throws InputError otherwise.
Spending parse_spending(const std::string& name);

// Cumulative two-sided alpha spent by information fraction t in [0, 1].
double alpha_spent(Spending s, double alpha, double t);

// The design: fractions, the two-sided z boundary of each look (|Z_k| >= z[k]
// stops with a rejection) and the cumulative alpha spent through each look.
struct Boundaries {
  std::vector<double> t;
  std::vector<double> z;
  std::vector<double> spent;
  // Of each look: the half-width of its continuation region on the S scale
  // and the sub-density of S there (evenly spaced points), kept so that
  // stagewise_p need not integrate again.
  std::vector<double> half_width;
  std::vector<std::vector<double>> alive;
};

// Throws std::invalid_argument unless 0 < t_1 < ... < t_K = 1 and 0 < alpha < 1.
// Memoised per process: a campaign's design is fixed and the integration
// takes ~10 ms, which the coordinator would otherwise pay whenever a job ends.
Boundaries group_sequential_bounds(Spending s, double alpha, const std::vector<double>& t);

// Stage-wise ordering adjusted p of a stop at look k (0-based) with statistic
// z: the null chance of crossing an earlier boundary, plus that of reaching
// look k and showing |Z_k| >= |z|. Equals the two-sided p at k = 0.
double stagewise_p(const Boundaries& b, int k, double z);

// Chance, under the drift the data at look k show (the current trend), that
// |Z| ends at or beyond the last boundary on the side of z. 1 at the last look
// if |z| crosses it there, else 0.
double conditional_power(const Boundaries& b, int k, double z);

// Standard normal CDF and the two-sided p -> |z| conversion (p in (0, 1]; p =
// 0 gives +infinity).
double normal_cdf(double x);
double z_of_two_sided_p(double p);

}  // namespace tom::coord
