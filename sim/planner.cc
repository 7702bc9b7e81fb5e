#include "sim/planner.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "sim/base/error.h"

namespace tom::sim {

const char* rollout_name(Rollout r) {
  return r == Rollout::kRandom ? "random" : "toward-sample";
}

Rollout parse_rollout(const std::string& name) {
  if (name == "toward-sample") return Rollout::kTowardSample;
  if (name == "random") return Rollout::kRandom;
  throw InputError("unknown rollout policy '" + name + "' (valid: toward-sample, random)");
}

void validate(const PlannerSettings& s) {
  auto bad = [](const std::string& what) { throw InputError("planner: " + what); };
  if (s.simulations < 1)
    bad("simulations must be >= 1 (got " + std::to_string(s.simulations) + ")");
  if (!(s.discount > 0.0 && s.discount <= 1.0))
    bad("discount must be in (0, 1] (got " + std::to_string(s.discount) + ")");
  if (s.depth < 1) bad("depth must be >= 1 (got " + std::to_string(s.depth) + ")");
  if (!(s.exploration >= 0.0) || !std::isfinite(s.exploration))
    bad("exploration constant must be finite and >= 0 (got " + std::to_string(s.exploration) + ")");
  if (!std::isfinite(s.step_reward) || !std::isfinite(s.goal_reward)) bad("rewards must be finite");
  if (!(s.toward_probability >= 0.0 && s.toward_probability <= 1.0))
    bad("toward probability must be in [0, 1] (got " + std::to_string(s.toward_probability) + ")");
}

namespace {
// kSetBits[m] lists the set bits of the 9-bit mask m, kBitCount[m] how many.
struct BitTable {
  std::array<std::array<uint8_t, kNumActions>, 512> bits{};
  std::array<uint8_t, 512> count{};
  BitTable() {
    for (int m = 0; m < 512; ++m) {
      int n = 0;
      for (int b = 0; b < kNumActions; ++b)
        if (m & (1 << b)) bits[m][n++] = static_cast<uint8_t>(b);
      count[m] = static_cast<uint8_t>(n);
    }
  }
};
const BitTable& bit_table() {
  static const BitTable table;
  return table;
}
// Picks one set bit of `mask` uniformly; mask must be non-zero.
inline int pick(uint16_t mask, Rng& rng) {
  const BitTable& t = bit_table();
  return t.bits[mask][rng.below(t.count[mask])];
}
}  // namespace

Pomcp::Pomcp(const Map& map, const FieldOfView& view, const PlannerSettings& settings,
             double detection)
    : map_(map), view_(view), s_(settings), detection_(detection) {
  validate(settings);
  if (!(detection > 0.0 && detection <= 1.0))
    throw InputError("detection probability must be in (0, 1] (got " + std::to_string(detection) +
                     ")");
  legal_.assign(static_cast<size_t>(map.cells()), 0);
  for (int c = 0; c < map.cells(); ++c)
    for (int a = 0; a < kNumActions; ++a)
      if (map.useful(c, a)) legal_[static_cast<size_t>(c)] |= static_cast<uint16_t>(1u << a);
  const size_t expected = static_cast<size_t>(settings.simulations) + 1;
  hist_.reserve(expected);
  act_.reserve(expected * kNumActions);
  edges_.reserve(expected);
  (void)bit_table();
}

int32_t Pomcp::new_hist() {
  hist_.push_back(HistNode{});
  return static_cast<int32_t>(hist_.size() - 1);
}

int32_t Pomcp::expand_actions(int32_t hist, int /*position*/) {
  const int32_t first = static_cast<int32_t>(act_.size());
  act_.resize(act_.size() + kNumActions);
  hist_[static_cast<size_t>(hist)].first_action = first;
  return first;
}

int Pomcp::observe(int position, int target, Rng& rng) const {
  if (!view_.sees(position, target)) return kNothing;
  if (detection_ < 1.0 && !rng.bernoulli(detection_)) return kNothing;
  return target;
}

double Pomcp::rollout(int position, int target, int depth, Rng& rng) {
  double total = 0.0, discount = 1.0;
  const bool toward = s_.rollout == Rollout::kTowardSample;
  for (int d = depth; d < s_.depth; ++d) {
    int a;
    if (toward && rng.uniform() < s_.toward_probability)
      a = pick(map_.toward_mask(position, target), rng);
    else
      a = pick(legal_[static_cast<size_t>(position)], rng);
    position = map_.step(position, a);
    if (position == target) return total + discount * s_.goal_reward;
    total += discount * s_.step_reward;
    discount *= s_.discount;
  }
  return total;
}

double Pomcp::simulate(int32_t hist, int position, int target, int depth, Rng& rng) {
  if (depth >= s_.depth) return 0.0;
  const uint16_t legal = legal_[static_cast<size_t>(position)];
  const int32_t first = hist_[static_cast<size_t>(hist)].first_action;
  const int parent_visits = hist_[static_cast<size_t>(hist)].visits;

  // UCB1; untried actions first, ties broken at random.
  int chosen = -1;
  uint16_t untried = 0;
  for (int a = 0; a < kNumActions; ++a)
    if ((legal >> a & 1) && act_[static_cast<size_t>(first + a)].visits == 0)
      untried = static_cast<uint16_t>(untried | (1u << a));
  if (untried) {
    chosen = pick(untried, rng);
  } else {
    const double log_n = std::log(static_cast<double>(parent_visits));
    double best = -std::numeric_limits<double>::infinity();
    int ties = 0;
    for (int a = 0; a < kNumActions; ++a) {
      if (!(legal >> a & 1)) continue;
      const ActionNode& node = act_[static_cast<size_t>(first + a)];
      const double u = node.value + s_.exploration * std::sqrt(log_n / node.visits);
      if (u > best) {
        best = u;
        chosen = a;
        ties = 1;
      } else if (u == best && rng.below(static_cast<uint32_t>(++ties)) == 0) {
        chosen = a;  // reservoir choice among equals
      }
    }
  }

  const int next = map_.step(position, chosen);
  double total;
  if (next == target) {
    total = s_.goal_reward;  // terminal
  } else {
    const int obs = observe(next, target, rng);
    int32_t child = -1;
    for (int32_t e = act_[static_cast<size_t>(first + chosen)].first_child; e >= 0;
         e = edges_[static_cast<size_t>(e)].next)
      if (edges_[static_cast<size_t>(e)].obs == obs) {
        child = edges_[static_cast<size_t>(e)].child;
        break;
      }
    if (child < 0) {
      // Expand one node, then estimate its value by a rollout.
      child = new_hist();
      expand_actions(child, next);
      ActionNode& an = act_[static_cast<size_t>(first + chosen)];
      edges_.push_back(Edge{obs, child, an.first_child});
      an.first_child = static_cast<int32_t>(edges_.size() - 1);
      hist_[static_cast<size_t>(child)].visits = 1;
      total = s_.step_reward + s_.discount * rollout(next, target, depth + 1, rng);
    } else {
      total = s_.step_reward + s_.discount * simulate(child, next, target, depth + 1, rng);
    }
  }
  hist_[static_cast<size_t>(hist)].visits += 1;
  ActionNode& node = act_[static_cast<size_t>(first + chosen)];
  node.visits += 1;
  node.value += (total - node.value) / node.visits;
  return total;
}

int Pomcp::plan(int position, const Belief& belief, Rng& rng) {
  hist_.clear();
  act_.clear();
  edges_.clear();
  support_.clear();
  cdf_.clear();
  const Eigen::VectorXd& p = belief.probabilities();
  double acc = 0.0;
  for (Eigen::Index c = 0; c < p.size(); ++c) {
    if (p[c] <= 0.0) continue;
    acc += p[c];
    support_.push_back(static_cast<int>(c));
    cdf_.push_back(acc);
  }
  if (support_.empty()) throw InputError("planner: belief has no support");
  root_ = new_hist();
  expand_actions(root_, position);
  for (int i = 0; i < s_.simulations; ++i) {
    // Root sampling: the target is drawn from the exact belief, not from particles.
    const double u = rng.uniform() * acc;
    size_t k = static_cast<size_t>(std::upper_bound(cdf_.begin(), cdf_.end(), u) - cdf_.begin());
    if (k >= support_.size()) k = support_.size() - 1;
    simulate(root_, position, support_[k], 0, rng);
  }
  // Best value among tried actions, ties at random.
  const uint16_t legal = legal_[static_cast<size_t>(position)];
  const int32_t first = hist_[static_cast<size_t>(root_)].first_action;
  int chosen = kStay, ties = 0;
  double best = -std::numeric_limits<double>::infinity();
  for (int a = 0; a < kNumActions; ++a) {
    const ActionNode& node = act_[static_cast<size_t>(first + a)];
    if (!(legal >> a & 1) || node.visits == 0) continue;
    if (node.value > best) {
      best = node.value;
      chosen = a;
      ties = 1;
    } else if (node.value == best && rng.below(static_cast<uint32_t>(++ties)) == 0) {
      chosen = a;
    }
  }
  return chosen;
}

double Pomcp::root_value(int action) const {
  if (root_ < 0) return 0.0;
  return act_[static_cast<size_t>(hist_[static_cast<size_t>(root_)].first_action + action)].value;
}

int Pomcp::root_visits(int action) const {
  if (root_ < 0) return 0;
  return act_[static_cast<size_t>(hist_[static_cast<size_t>(root_)].first_action + action)].visits;
}

}  // namespace tom::sim
