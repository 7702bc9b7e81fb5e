#include "coordinator/analysis/stats.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <boost/math/distributions/students_t.hpp>

namespace tom::coord {
namespace {

bool all_equal(const std::vector<double>& v) {
  for (double x : v)
    if (x != v.front()) return false;
  return true;
}

// Two-sided p-value of statistic t with df degrees of freedom.
std::optional<double> two_sided_p(double t, double df) {
  if (!std::isfinite(t) || !(df > 0) || !std::isfinite(df)) return std::nullopt;
  try {
    const boost::math::students_t dist(df);
    const double p = 2.0 * boost::math::cdf(boost::math::complement(dist, std::fabs(t)));
    return std::min(1.0, std::max(0.0, p));
  } catch (const std::exception&) {
    return std::nullopt;  // Boost refused the arguments: leave p undefined
  }
}

TestResult degenerate_result(double diff) {
  TestResult r;
  r.degenerate = true;
  r.p = diff == 0.0 ? 1.0 : 0.0;
  r.note = "zero variance";
  return r;
}

}  // namespace

double mean(const std::vector<double>& v) {
  if (v.empty()) throw std::invalid_argument("mean of an empty sample");
  if (all_equal(v)) return v.front();  // avoids 0.1+0.1+0.1 != 0.3 style rounding
  double s = 0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

std::optional<double> sample_variance(const std::vector<double>& v) {
  if (v.size() < 2) return std::nullopt;
  if (all_equal(v)) return 0.0;
  const double m = mean(v);
  double ss = 0;
  for (double x : v) ss += (x - m) * (x - m);
  return ss / static_cast<double>(v.size() - 1);
}

Summary summarize(const std::vector<double>& v) {
  Summary s;
  s.n = static_cast<int>(v.size());
  if (v.empty()) return s;
  s.mean = mean(v);
  s.variance = sample_variance(v);
  return s;
}

TestResult welch_t_test(const std::vector<double>& a, const std::vector<double>& b) {
  TestResult r;
  if (a.size() < 2 || b.size() < 2) {
    r.note = "fewer than 2 seeds";
    return r;
  }
  const double diff = mean(a) - mean(b);
  const double qa = *sample_variance(a) / static_cast<double>(a.size());
  const double qb = *sample_variance(b) / static_cast<double>(b.size());
  const double q = qa + qb;
  if (q == 0.0) return degenerate_result(diff);
  const double t = diff / std::sqrt(q);
  // Welch–Satterthwaite. A zero-variance group contributes 0 to both sums.
  const double df =
      q * q /
      (qa * qa / static_cast<double>(a.size() - 1) + qb * qb / static_cast<double>(b.size() - 1));
  r.t = t;
  r.df = df;
  r.p = two_sided_p(t, df);
  if (!r.p) r.note = "p-value not computable";
  return r;
}

TestResult paired_t_test(const std::vector<std::pair<double, double>>& pairs) {
  TestResult r;
  if (pairs.size() < 2) {
    r.note = "fewer than 2 paired seeds";
    return r;
  }
  std::vector<double> d;
  d.reserve(pairs.size());
  for (const auto& [a, b] : pairs) d.push_back(a - b);
  const double md = mean(d);
  const double vd = *sample_variance(d);
  if (vd == 0.0) return degenerate_result(md);
  const double t = md / std::sqrt(vd / static_cast<double>(d.size()));
  r.t = t;
  r.df = static_cast<double>(d.size() - 1);
  r.p = two_sided_p(t, *r.df);
  if (!r.p) r.note = "p-value not computable";
  return r;
}

}  // namespace tom::coord
