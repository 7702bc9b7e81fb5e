// Statistics of one table cell (SPEC §6): mean and sample variance over seeds, the
// difference bel − nobel and a two-sided t-test p-value (Welch by default, paired by
// seed as an option). Units are whatever the caller passes: the tables pass percent,
// so variances are in %². Every function is pure and thread-safe.
//
// Degenerate cases never give NaN (docs/analysis.md):
//  - fewer than 2 values in a group: variance and p-value are undefined (nullopt,
//    rendered "n/a");
//  - both groups with zero variance (every seed gave the same accuracy): p = 1 when the
//    means are equal and p = 0 when they differ — the limits of the test as the spread
//    goes to zero — and `degenerate` says so.
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace tom::coord {

// Arithmetic mean; requires a non-empty vector (throws std::invalid_argument otherwise).
// Exactly the common value when all values are equal.
double mean(const std::vector<double>& v);

// Sample variance (divisor n − 1); nullopt for fewer than 2 values; exactly 0 when all
// values are equal.
std::optional<double> sample_variance(const std::vector<double>& v);

// Summary of one group of seeds.
struct Summary {
  int n = 0;
  double mean = 0;                 // meaningful only if n > 0
  std::optional<double> variance;  // n >= 2
};
Summary summarize(const std::vector<double>& v);  // n = 0 for an empty vector

// Result of a two-sided t-test.
struct TestResult {
  std::optional<double> p;   // nullopt: undefined (too few values)
  std::optional<double> t;   // statistic, a − b over its standard error
  std::optional<double> df;  // degrees of freedom (Welch–Satterthwaite for Welch)
  bool degenerate = false;   // zero variance: p is the limit 0 or 1, t and df unset
  std::string note;          // why p is undefined or degenerate; empty otherwise
};

// Welch's unequal-variance t-test of mean(a) − mean(b), two-sided, with Boost.Math's
// Student t distribution and Welch–Satterthwaite degrees of freedom.
TestResult welch_t_test(const std::vector<double>& a, const std::vector<double>& b);

// Paired t-test on (a_i, b_i) pairs (e.g. bel and nobel with the same seed), two-sided,
// n − 1 degrees of freedom.
TestResult paired_t_test(const std::vector<std::pair<double, double>>& pairs);

}  // namespace tom::coord
