// Planner speed: microseconds per POMCP simulation and trajectories per second
// at 250 simulations per step, one core, for both rollout policies.
// Run: build/bench/sim_planner_bench  (numbers go to docs/performance.md)
#include <benchmark/benchmark.h>

#include "sim/base/rng.h"
#include "sim/dataset.h"
#include "sim/episode.h"

namespace {

using namespace tom::sim;

void BM_Episode(benchmark::State& state, Rollout rollout) {
  PlannerSettings ps;
  ps.rollout = rollout;
  ps.simulations = static_cast<int>(state.range(0));
  std::vector<Map> maps;
  std::vector<FieldOfView> views;
  for (int i = 0; i < 20; ++i) maps.push_back(generate_map(MapSettings{}, 1000 + i));
  for (const Map& m : maps) views.emplace_back(m, ViewSettings{});
  long sims = 0, episodes = 0;
  uint64_t k = 0;
  for (auto _ : state) {
    const size_t i = k % maps.size();
    Rng pick(derive_seed(7, k));
    const auto& free = maps[i].free_cells();
    const int s = free[pick.below(static_cast<uint32_t>(free.size()))];
    int t = s;
    while (t == s) t = free[pick.below(static_cast<uint32_t>(free.size()))];
    Trajectory tr = run_episode(maps[i], views[i], ps, EpisodeSettings{}, s, t, k);
    benchmark::DoNotOptimize(tr.positions.data());
    sims += static_cast<long>(tr.steps()) * ps.simulations;
    ++episodes;
    ++k;
  }
  state.counters["us_per_sim"] = benchmark::Counter(
      static_cast<double>(sims) / 1e6, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["trajectories_per_s"] =
      benchmark::Counter(static_cast<double>(episodes), benchmark::Counter::kIsRate);
  state.counters["steps_per_traj"] = static_cast<double>(sims) / ps.simulations / episodes;
}

BENCHMARK_CAPTURE(BM_Episode, toward_sample, Rollout::kTowardSample)
    ->Arg(250)
    ->Arg(25)
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0);
BENCHMARK_CAPTURE(BM_Episode, random, Rollout::kRandom)
    ->Arg(250)
    ->Arg(25)
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0);

// The 300-map training set (9000 trajectories) on all cores, as `tomsweep plan` makes it.
void BM_TrainingSet300(benchmark::State& state) {
  DatasetSettings s;
  s.maps = static_cast<int>(state.range(0));
  for (auto _ : state) {
    Dataset d = generate_dataset(s, static_cast<int>(state.range(1)));
    benchmark::DoNotOptimize(d.trajectories.data());
  }
}
BENCHMARK(BM_TrainingSet300)
    ->Args({300, 2})
    ->Args({300, 1})
    ->Unit(benchmark::kSecond)
    ->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
