#include "sim/episode_stats.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace tom::sim {

namespace {
double entropy_bits(const float* p, int n) {
  double h = 0.0;
  for (int i = 0; i < n; ++i)
    if (p[i] > 0.0f) h -= p[i] * std::log2(static_cast<double>(p[i]));
  return h;
}

EpisodeStats summarise(const Dataset& d, int simulations) {
  EpisodeStats s;
  s.simulations = simulations;
  std::vector<double> steps;
  double out_sum = 0.0, h0 = 0.0, hseen = 0.0;
  int nseen = 0;
  const int cap = d.settings.episode.step_cap;
  for (const Trajectory& t : d.trajectories) {
    if (simulations && static_cast<int>(t.simulations) != simulations) continue;
    ++s.trajectories;
    s.samples += t.steps();
    const double n = t.reached ? t.steps() : cap;
    steps.push_back(n);
    if (t.reached) s.reach_rate += 1.0;
    if (!t.seen.empty() && !t.seen[0]) {
      ++s.out_of_view;
      out_sum += n;
    }
    if (!t.beliefs.empty()) {
      const int cells = d.maps[t.map].cells();
      h0 += entropy_bits(t.belief(0, cells), cells);
      for (size_t k = 1; k < t.seen.size(); ++k)
        if (t.seen[k] && !t.seen[k - 1]) {
          hseen += entropy_bits(t.belief(static_cast<int>(k - 1), cells), cells);
          ++nseen;
          break;
        }
    }
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (s.trajectories == 0) return s;
  s.reach_rate /= s.trajectories;
  double sum = 0.0;
  for (double v : steps) sum += v;
  s.mean_steps = sum / s.trajectories;
  std::sort(steps.begin(), steps.end());
  const size_t m = steps.size() / 2;
  s.median_steps = steps.size() % 2 ? steps[m] : 0.5 * (steps[m - 1] + steps[m]);
  s.mean_steps_out_of_view = s.out_of_view ? out_sum / s.out_of_view : nan;
  s.entropy_start = d.has_beliefs() ? h0 / s.trajectories : nan;
  s.entropy_first_seen = (d.has_beliefs() && nseen) ? hseen / nseen : nan;
  return s;
}
}  // namespace

std::vector<EpisodeStats> episode_stats(const Dataset& d) {
  std::vector<EpisodeStats> out{summarise(d, 0)};
  if (d.settings.simulations.size() > 1)
    for (int n : d.settings.simulations) out.push_back(summarise(d, n));
  return out;
}

}  // namespace tom::sim
