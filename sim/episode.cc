#include "sim/episode.h"

#include "sim/base/error.h"
#include "sim/base/rng.h"
#include "sim/belief.h"

namespace tom::sim {

void validate(const EpisodeSettings& s) {
  if (s.step_cap < 1)
    throw InputError("episode: step cap must be >= 1 (got " + std::to_string(s.step_cap) + ")");
  if (!(s.detection > 0.0 && s.detection <= 1.0))
    throw InputError("episode: detection probability must be in (0, 1] (got " +
                     std::to_string(s.detection) + ")");
  if (s.pad_to != 0 && (s.pad_to < s.step_cap || s.pad_to > kMaxPadTo))
    throw InputError("episode: pad_to must be 0 or in step_cap.." + std::to_string(kMaxPadTo) +
                     " (a padded episode holds every step of a search; step_cap is " +
                     std::to_string(s.step_cap) + "), got " + std::to_string(s.pad_to));
}

Trajectory run_episode(const Map& map, const FieldOfView& view, const PlannerSettings& planner,
                       const EpisodeSettings& episode, int start, int target, uint64_t seed) {
  validate(episode);
  if (start < 0 || start >= map.cells() || map.wall(start) || target < 0 || target >= map.cells() ||
      map.wall(target) || start == target)
    throw InputError("episode: start and target must be distinct free cells");
  // Separate streams: the planner's draws never shift the world's.
  Rng plan_rng(derive_seed(seed, 0));
  Rng world_rng(derive_seed(seed, 1));
  Pomcp pomcp(map, view, planner, episode.detection);
  Belief belief(map, start);
  const int cells = map.cells();

  Trajectory t;
  t.simulations = static_cast<uint32_t>(planner.simulations);
  t.target = target;
  auto observe = [&](int position) {
    int seen = kNothing;
    if (view.sees(position, target) &&
        (episode.detection >= 1.0 || world_rng.bernoulli(episode.detection)))
      seen = target;
    belief.observe(view, position, seen, episode.detection);
    const bool ever = seen != kNothing || (!t.seen.empty() && t.seen.back());
    t.seen.push_back(ever ? 1 : 0);
    const Eigen::VectorXd& p = belief.probabilities();
    for (int c = 0; c < cells; ++c) t.beliefs.push_back(static_cast<float>(p[c]));
  };

  int position = start;
  t.positions.push_back(static_cast<int16_t>(position));
  observe(position);
  while (position != target && t.steps() < episode.step_cap) {
    const int action = pomcp.plan(position, belief, plan_rng);
    position = map.step(position, action);
    t.actions.push_back(static_cast<uint8_t>(action));
    t.positions.push_back(static_cast<int16_t>(position));
    observe(position);
  }
  t.reached = position == target;
  // The fixed-horizon reading: the actor stays on the target it has reached.
  while (t.reached && t.steps() < episode.pad_to) {
    t.actions.push_back(static_cast<uint8_t>(kStay));
    t.positions.push_back(static_cast<int16_t>(position));
    observe(position);
  }
  return t;
}

}  // namespace tom::sim
