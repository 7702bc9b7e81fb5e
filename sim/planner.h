// POMCP (Silver & Veness 2010) with root sampling from the exact belief.
//
// State = (actor cell, target cell); the actor cell is known, so each
// simulation draws only the target from the exact belief at the root, then
// descends the search tree by UCB1, expands one history node and finishes with
// a rollout. Observation branches are keyed by what the view shows (the
// target's cell, or nothing). Known weakness: with few simulations the tree is
// shallow and the rollout policy dominates; `exploration` (the reward range by
// default) is the parameter that most needs tuning on other reward scales.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "sim/base/rng.h"
#include "sim/belief.h"
#include "sim/map.h"
#include "sim/view.h"

namespace tom::sim {

enum class Rollout : uint8_t {
  kTowardSample = 0,  // shortest-path step to the sampled target w.p. `toward_probability`
  kRandom = 1,        // uniform over non-wall moves (Silver's policy)
};

// Returns "toward-sample" or "random".
const char* rollout_name(Rollout r);
// Parses a rollout name; throws InputError listing the valid names.
Rollout parse_rollout(const std::string& name);

struct PlannerSettings {
  int simulations = 250;
  double discount = 0.95;
  int depth = 40;
  double exploration = 101.0;  // UCB1 constant = reward range
  double step_reward = -1.0;
  double goal_reward = 100.0;  // replaces the step reward on the step that reaches the target
  Rollout rollout = Rollout::kTowardSample;
  double toward_probability = 0.75;
};

// Throws InputError naming the first bad field.
void validate(const PlannerSettings& s);

// One planner bound to one map. Reuses its node storage between calls, so keep
// one per thread; not thread-safe. The map and view must outlive it.
class Pomcp {
 public:
  // `detection` is the episode's detection probability, so that the planner's
  // model of its own observations is the real one.
  Pomcp(const Map& map, const FieldOfView& view, const PlannerSettings& settings, double detection);

  // Runs `settings.simulations` simulations from `position` under `belief`
  // and returns the action with the best value (ties broken with `rng`).
  int plan(int position, const Belief& belief, Rng& rng);

  // Statistics of the last plan(): tree history nodes and the root values.
  int last_tree_nodes() const { return static_cast<int>(hist_.size()); }
  double root_value(int action) const;
  int root_visits(int action) const;

 private:
  struct ActionNode {
    int32_t visits = 0;
    double value = 0.0;        // running mean return
    int32_t first_child = -1;  // edge list of observation -> history node
  };
  struct HistNode {
    int32_t visits = 0;
    int32_t first_action = -1;  // index of kNumActions consecutive ActionNodes
  };
  struct Edge {
    int32_t obs;
    int32_t child;
    int32_t next;
  };

  int32_t new_hist();
  int32_t expand_actions(int32_t hist, int position);
  double simulate(int32_t hist, int position, int target, int depth, Rng& rng);
  double rollout(int position, int target, int depth, Rng& rng);
  int observe(int position, int target, Rng& rng) const;

  const Map& map_;
  const FieldOfView& view_;
  PlannerSettings s_;
  double detection_;
  std::vector<HistNode> hist_;
  std::vector<ActionNode> act_;
  std::vector<Edge> edges_;
  std::vector<int> support_;     // cells with belief > 0 at the root
  std::vector<double> cdf_;      // cumulative belief over support_
  std::vector<uint16_t> legal_;  // per cell: mask of actions that move, plus kStay
  int32_t root_ = -1;
};

}  // namespace tom::sim
