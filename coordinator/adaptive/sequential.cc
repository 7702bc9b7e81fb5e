#include "coordinator/adaptive/sequential.h"

#include <cmath>
#include <limits>
#include <map>
#include <mutex>
#include <stdexcept>
#include <tuple>
#include <vector>

#include <boost/math/distributions/normal.hpp>

#include "sim/base/error.h"

namespace tom::coord {
namespace {

// Grid points over the continuation region of one look: fine enough that the
// spent alpha of 3-5 looks matches Monte Carlo to 1e-4 (tests).
constexpr int kGrid = 1201;
// A boundary above this spends nothing that double precision can see.
constexpr double kNoBoundary = 12.0;

double phi(double x) {
  return std::exp(-0.5 * x * x) / std::sqrt(2 * M_PI);
}

// The sub-density of S_k on (-a, a) restricted to paths that never crossed.
struct Density {
  double a = 0;           // half-width on the S scale
  std::vector<double> f;  // values at kGrid evenly spaced points of [-a, a]
  double x(int i) const { return -a + 2 * a * i / (kGrid - 1); }
  double h() const { return 2 * a / (kGrid - 1); }
};

// Simpson weights for kGrid (odd) points.
double simpson_weight(int i) {
  if (i == 0 || i == kGrid - 1) return 1.0 / 3;
  return i % 2 ? 4.0 / 3 : 2.0 / 3;
}

// Chance of |S_k| >= c (S scale) for paths alive at k-1 (density d), with an
// increment of variance dt.
double crossing(const Density& d, double dt, double c) {
  const double sd = std::sqrt(dt);
  double p = 0;
  for (int i = 0; i < kGrid; ++i) {
    const double u = d.x(i);
    const double tail = normal_cdf((-c - u) / sd) + 1 - normal_cdf((c - u) / sd);
    p += simpson_weight(i) * d.f[i] * tail;
  }
  return p * d.h();
}

Density first_density(double t1, double a) {
  Density d;
  d.a = a;
  d.f.resize(kGrid);
  const double sd = std::sqrt(t1);
  for (int i = 0; i < kGrid; ++i) d.f[i] = phi(d.x(i) / sd) / sd;
  return d;
}

Density next_density(const Density& prev, double dt, double a) {
  Density d;
  d.a = a;
  d.f.assign(kGrid, 0);
  const double sd = std::sqrt(dt);
  for (int j = 0; j < kGrid; ++j) {
    const double s = d.x(j);
    double v = 0;
    for (int i = 0; i < kGrid; ++i) v += simpson_weight(i) * prev.f[i] * phi((s - prev.x(i)) / sd);
    d.f[j] = v * prev.h() / sd;
  }
  return d;
}

// Chance under the null of reaching look k alive and |Z_k| >= z there.
double tail_at(const Boundaries& b, int k, double z) {
  if (k == 0) return 2 * (1 - normal_cdf(z));
  Density d;
  d.a = b.half_width[k - 1];
  d.f = b.alive[k - 1];
  return crossing(d, b.t[k] - b.t[k - 1], z * std::sqrt(b.t[k]));
}

}  // namespace

Spending parse_spending(const std::string& name) {
  if (name == "obrien-fleming") return Spending::kOBrienFleming;
  if (name == "pocock") return Spending::kPocock;
  throw InputError("unknown alpha-spending function '" + name +
                   "' (known: obrien-fleming, pocock)");
}

double normal_cdf(double x) {
  return 0.5 * std::erfc(-x / std::sqrt(2.0));
}

double z_of_two_sided_p(double p) {
  if (p <= 0) return std::numeric_limits<double>::infinity();
  if (p >= 1) return 0;
  return boost::math::quantile(boost::math::complement(boost::math::normal(), p / 2));
}

double alpha_spent(Spending s, double alpha, double t) {
  if (t <= 0) return 0;
  if (t >= 1) return alpha;
  if (s == Spending::kPocock) return alpha * std::log(1 + (std::exp(1.0) - 1) * t);
  const double z = z_of_two_sided_p(alpha);
  return 2 - 2 * normal_cdf(z / std::sqrt(t));
}

namespace {

Boundaries integrate_bounds(Spending s, double alpha, const std::vector<double>& t) {
  if (!(alpha > 0 && alpha < 1)) throw std::invalid_argument("alpha must be in (0, 1)");
  if (t.empty() || std::abs(t.back() - 1) > 1e-12)
    throw std::invalid_argument("the last information fraction must be 1");
  for (size_t k = 0; k < t.size(); ++k)
    if (!(t[k] > 0) || (k && !(t[k] > t[k - 1])))
      throw std::invalid_argument("information fractions must be ascending in (0, 1]");
  Boundaries b;
  b.t = t;
  std::vector<Density> dens;
  double spent_before = 0;
  for (size_t k = 0; k < t.size(); ++k) {
    const double target = alpha_spent(s, alpha, t[k]) - spent_before;
    double z = kNoBoundary;
    if (target > 1e-15) {
      // The tail chance falls as z rises: bisect on [0, kNoBoundary].
      double lo = 0, hi = kNoBoundary;
      for (int it = 0; it < 60; ++it) {
        const double mid = 0.5 * (lo + hi);
        const double p = k == 0 ? 2 * (1 - normal_cdf(mid))
                                : crossing(dens.back(), t[k] - t[k - 1], mid * std::sqrt(t[k]));
        (p > target ? lo : hi) = mid;
      }
      z = 0.5 * (lo + hi);
    }
    b.z.push_back(z);
    const double p = k == 0 ? 2 * (1 - normal_cdf(z))
                            : crossing(dens.back(), t[k] - t[k - 1], z * std::sqrt(t[k]));
    spent_before += p;
    b.spent.push_back(spent_before);
    const double a = std::min(z, kNoBoundary) * std::sqrt(t[k]);
    dens.push_back(k == 0 ? first_density(t[0], a) : next_density(dens.back(), t[k] - t[k - 1], a));
    b.half_width.push_back(a);
    b.alive.push_back(dens.back().f);
  }
  return b;
}

}  // namespace

Boundaries group_sequential_bounds(Spending s, double alpha, const std::vector<double>& t) {
  using Key = std::tuple<int, double, std::vector<double>>;
  static std::mutex mu;
  static std::map<Key, Boundaries> memo;
  const Key key{static_cast<int>(s), alpha, t};
  {
    std::lock_guard<std::mutex> g(mu);
    if (const auto it = memo.find(key); it != memo.end()) return it->second;
  }
  Boundaries b = integrate_bounds(s, alpha, t);  // throws on a bad design: nothing kept
  std::lock_guard<std::mutex> g(mu);
  return memo.emplace(key, std::move(b)).first->second;
}

double stagewise_p(const Boundaries& b, int k, double z) {
  if (k < 0 || k >= static_cast<int>(b.z.size())) throw std::invalid_argument("no such look");
  z = std::abs(z);
  if (std::isinf(z)) return k == 0 ? 0 : b.spent[k - 1];
  const double before = k == 0 ? 0 : b.spent[k - 1];
  return std::min(1.0, before + tail_at(b, k, z));
}

double conditional_power(const Boundaries& b, int k, double z) {
  if (k < 0 || k >= static_cast<int>(b.z.size())) throw std::invalid_argument("no such look");
  z = std::abs(z);
  const int last = static_cast<int>(b.z.size()) - 1;
  if (k == last) return z >= b.z[last] ? 1 : 0;
  if (std::isinf(z)) return 1;
  const double t = b.t[k];
  const double drift = z / std::sqrt(t);  // per unit of information
  const double s = z * std::sqrt(t);
  return 1 - normal_cdf((b.z[last] - s - drift * (1 - t)) / std::sqrt(1 - t));
}

}  // namespace tom::coord
