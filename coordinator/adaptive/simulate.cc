#include "coordinator/adaptive/simulate.h"

#include <algorithm>
#include <cmath>

#include "coordinator/adaptive/sequential.h"
#include "coordinator/analysis/stats.h"
#include "sim/base/error.h"
#include "sim/base/rng.h"

namespace tom::coord {
namespace {

double normal(sim::Rng& rng) {
  // Box-Muller on the project's generator (std::normal_distribution is not
  // the same across standard libraries).
  const double u1 = 1.0 - rng.uniform(), u2 = rng.uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2 * M_PI * u2);
}

// p of the paired t-test of the first n differences.
std::optional<double> paired_p(const std::vector<double>& d, int n) {
  std::vector<std::pair<double, double>> pairs;
  for (int i = 0; i < n; ++i) pairs.push_back({d[i], 0.0});
  return paired_t_test(pairs).p;
}

}  // namespace

std::vector<CellSpread> measured_spreads(const std::vector<TableSet>& sets) {
  std::vector<CellSpread> out;
  for (const TableSet& set : sets)
    for (const Table& t : set.tables)
      for (const TableRow& row : t.rows) {
        const Cell& c = row.cell;
        if (!c.paired || !c.test.t || !c.diff || *c.test.t == 0) continue;
        const int n = std::min(c.bel.n, c.nobel.n);
        std::string name = t.id;
        for (const auto& k : row.keys) name += " " + k;
        out.push_back({name, c.maps, std::abs(*c.diff) * std::sqrt(n) / std::abs(*c.test.t)});
      }
  return out;
}

SequentialSim simulate_sequential(const Campaign& c, const std::vector<CellSpread>& cells,
                                  double effect, int campaigns, uint64_t seed) {
  const Campaign::Adaptive& a = c.adaptive;
  if (!a.sequential) throw InputError(c.source + ": the campaign has no sequential seeds");
  if (cells.empty()) throw InputError("no cells with a measured spread to simulate");
  std::vector<double> t;
  for (int n : a.looks) t.push_back(static_cast<double>(n) / a.looks.back());
  const Boundaries b = group_sequential_bounds(parse_spending(a.spending), c.alpha, t);
  const int max_seeds = a.looks.back();
  const int looks = static_cast<int>(a.looks.size());
  SequentialSim s;
  s.effect = effect;
  s.campaigns = campaigns;
  s.cells = static_cast<int>(cells.size());
  s.stopped_at.assign(looks, 0);
  sim::Rng rng(seed);
  long rejected_seq = 0, rejected_fixed = 0, disagree = 0;
  double seeds = 0;
  std::vector<std::vector<double>> d(cells.size(), std::vector<double>(max_seeds));
  for (int r = 0; r < campaigns; ++r) {
    for (size_t i = 0; i < cells.size(); ++i)
      for (double& x : d[i]) x = effect + cells[i].sd * normal(rng);
    std::vector<int> decided(cells.size(), 0);  // 0 open, 1 significant, 2 not
    int stop = looks - 1;
    for (int k = 0; k < looks; ++k) {
      bool all = true;
      for (size_t i = 0; i < cells.size(); ++i) {
        if (decided[i]) continue;
        const auto p = paired_p(d[i], a.looks[k]);
        const double z = p ? z_of_two_sided_p(*p) : 0;
        if (p && z >= b.z[k])
          decided[i] = 1;
        else if (k == looks - 1 || (p && conditional_power(b, k, z) < a.futility))
          decided[i] = 2;
        all = all && decided[i];
      }
      if (all) {
        stop = k;
        break;
      }
    }
    s.stopped_at[stop] += 1.0 / campaigns;
    seeds += a.looks[stop];
    for (size_t i = 0; i < cells.size(); ++i) {
      const auto p = paired_p(d[i], max_seeds);
      const bool fixed = p && *p < c.alpha;
      rejected_seq += decided[i] == 1;
      rejected_fixed += fixed;
      disagree += fixed != (decided[i] == 1);
    }
  }
  const double n = static_cast<double>(campaigns) * cells.size();
  s.reject_sequential = rejected_seq / n;
  s.reject_fixed = rejected_fixed / n;
  s.disagree = disagree / n;
  s.mean_seeds = seeds / campaigns;
  return s;
}

HalvingSim simulate_halving(const Campaign& c, const std::vector<double>& true_means, double sd,
                            int campaigns, uint64_t seed) {
  const Campaign::Adaptive& a = c.adaptive;
  if (!a.halving) throw InputError(c.source + ": the campaign has no learning-rate halving");
  if (true_means.size() != c.lr.size())
    throw InputError("simulate: " + std::to_string(true_means.size()) + " rate means for " +
                     std::to_string(c.lr.size()) + " rates");
  const int rates = static_cast<int>(c.lr.size());
  const int max_seeds = static_cast<int>(c.seeds.size());
  const int best =
      static_cast<int>(std::max_element(true_means.begin(), true_means.end()) - true_means.begin());
  HalvingSim h;
  h.campaigns = campaigns;
  sim::Rng rng(seed);
  std::vector<std::vector<double>> v(rates, std::vector<double>(max_seeds));
  auto mean_of = [&](int rate, int n) {
    double s = 0;
    for (int i = 0; i < n; ++i) s += v[rate][i];
    return s / n;
  };
  // Highest mean first; ties: the smaller rate (lower index), as the plan.
  auto order = [&](std::vector<int> alive, int n) {
    std::stable_sort(alive.begin(), alive.end(),
                     [&](int x, int y) { return mean_of(x, n) > mean_of(y, n); });
    return alive;
  };
  for (int r = 0; r < campaigns; ++r) {
    for (int i = 0; i < rates; ++i)
      for (double& x : v[i]) x = true_means[i] + sd * normal(rng);
    std::vector<int> alive(rates);
    for (int i = 0; i < rates; ++i) alive[i] = i;
    int had = 0;  // seeds each alive rate already ran
    for (int n = a.rung_seeds;; n *= 2) {
      const int seeds = std::min(n, max_seeds);
      h.mean_runs += static_cast<double>(alive.size()) * (seeds - had) / campaigns;
      had = seeds;
      const size_t keep = seeds == max_seeds ? 1 : std::max<size_t>(1, alive.size() / 2);
      std::vector<int> next = order(alive, seeds);
      next.resize(keep);
      std::sort(next.begin(), next.end());
      alive = next;
      if (alive.size() == 1) break;
    }
    h.mean_final_seeds += static_cast<double>(had) / campaigns;
    h.keep_best += (alive[0] == best) / static_cast<double>(campaigns);
    std::vector<int> all(rates);
    for (int i = 0; i < rates; ++i) all[i] = i;
    h.keep_best_fixed += (order(all, max_seeds)[0] == best) / static_cast<double>(campaigns);
  }
  return h;
}

}  // namespace tom::coord
