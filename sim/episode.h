// Episodes (SPEC §2–3): the actor plans, moves and observes until it stands on
// the target or the step cap is hit.
#pragma once

#include <cstdint>
#include <vector>

#include "sim/map.h"
#include "sim/planner.h"
#include "sim/view.h"

namespace tom::sim {

// Longest padded episode: step counts are stored as 16 bits.
constexpr int kMaxPadTo = 60000;

struct EpisodeSettings {
  int step_cap = 60;
  double detection = 1.0;  // detection probability inside the view
  // 0: the episode ends when the actor reaches the target (SPEC §2). L > 0:
  // a fixed horizon of L steps (the "after the target" reading of
  // docs/fidelity.md): an actor that reaches the target stays on it until the
  // trajectory has L steps, every stay a sample. L must hold the longest
  // search, so 0 or >= step_cap.
  int pad_to = 0;
};

// Throws InputError naming the first bad field.
void validate(const EpisodeSettings& s);

// One recorded episode. T = actions.size().
struct Trajectory {
  uint32_t map = 0;                // index into Dataset::maps
  uint32_t simulations = 0;        // the planner's simulations per step
  int32_t target = -1;             // target cell
  bool reached = false;            // true: stood on the target; false: capped
  std::vector<int16_t> positions;  // p_0..p_T
  std::vector<uint8_t> actions;    // a_0..a_{T-1}
  std::vector<uint8_t> seen;       // seen[t] = 1 if the target was seen at some step <= t
  std::vector<float> beliefs;      // (T+1) x cells: b_t after the observation at t;
                                   // empty for another agent's trajectory (beliefs unknown)
  int steps() const { return static_cast<int>(actions.size()); }
  // Belief at step t, `cells` floats.
  const float* belief(int t, int cells) const {
    return beliefs.data() + static_cast<size_t>(t) * cells;
  }
};

// Runs one episode from `start` to `target` (distinct free cells) with all
// randomness drawn from `seed`. Deterministic; thread-safe (no shared state).
Trajectory run_episode(const Map& map, const FieldOfView& view, const PlannerSettings& planner,
                       const EpisodeSettings& episode, int start, int target, uint64_t seed);

}  // namespace tom::sim
