#include "sps/encoding.h"

#include <algorithm>
#include <cstring>

#include "sim/error.h"

namespace tom::sps {

void append_samples(const sim::Dataset& d, int dataset_index, int min_history, uint32_t simulations,
                    std::vector<SampleRef>* out) {
  for (size_t j = 0; j < d.trajectories.size(); ++j) {
    const sim::Trajectory& tr = d.trajectories[j];
    if (simulations != 0 && tr.simulations != simulations) continue;
    for (int t = std::max(0, min_history); t < tr.steps(); ++t) {
      out->push_back(SampleRef{dataset_index, static_cast<int32_t>(j), t});
    }
  }
}

StepContext step_context(const sim::Map& map, const sim::FieldOfView& view,
                         const sim::Trajectory& tr, int t) {
  const size_t n = static_cast<size_t>(map.cells());
  StepContext c;
  c.visited.assign(n, 0);
  c.viewed.assign(n, 0);
  c.window_viewed.assign(n, 0);
  c.future.assign(n, 0);
  for (int s = 0; s <= t; ++s) {
    const int p = tr.positions[static_cast<size_t>(s)];
    c.visited[static_cast<size_t>(p)] = 1;
    const bool in_window = s >= t - kHistory;
    for (int v : view.visible(p)) {
      c.viewed[static_cast<size_t>(v)] = 1;
      if (in_window) c.window_viewed[static_cast<size_t>(v)] = 1;
    }
  }
  for (size_t s = static_cast<size_t>(t) + 1; s < tr.positions.size(); ++s) {
    c.future[static_cast<size_t>(tr.positions[s])] = 1;
  }
  return c;
}

namespace {

int parse_k(const std::string& name, size_t at) {
  if (at >= name.size() || name[at] < '1' || name[at] > '3') return 0;
  return name[at] - '0';
}

// Draws `count` distinct cells from `pool` (which it reorders) that are not
// yet in `taken`; appends them to `taken`. False if too few.
bool draw(std::vector<int>& pool, int count, sim::Rng& rng, std::vector<int>& taken) {
  pool.erase(std::remove_if(
                 pool.begin(), pool.end(),
                 [&](int c) { return std::find(taken.begin(), taken.end(), c) != taken.end(); }),
             pool.end());
  if (static_cast<int>(pool.size()) < count) return false;
  for (int i = 0; i < count; ++i) {
    const size_t j = static_cast<size_t>(i) +
                     rng.below(static_cast<uint32_t>(pool.size() - static_cast<size_t>(i)));
    std::swap(pool[static_cast<size_t>(i)], pool[j]);
    taken.push_back(pool[static_cast<size_t>(i)]);
  }
  return true;
}

}  // namespace

Condition parse_condition(const std::string& name) {
  Condition c;
  c.name = name;
  auto split_kind = [&](const std::string& prefix, Condition::Kind kind) {
    if (name.rfind(prefix, 0) != 0) return false;
    const int k = parse_k(name, prefix.size());
    const std::string rest = k ? name.substr(prefix.size() + 1) : std::string();
    if (k == 0 || (rest != "-seen" && rest != "-unseen")) {
      throw sim::InputError("unknown condition '" + name + "' (expected " + prefix + "K-seen or " +
                            prefix + "K-unseen with K = 1..3)");
    }
    c.kind = kind;
    c.k = k;
    c.seen = rest == "-seen";
    return true;
  };
  if (name == "global") {
    c.kind = Condition::kGlobal;
  } else if (name == "hidden") {
    c.kind = Condition::kHidden;
  } else if (split_kind("neglected-", Condition::kNeglected) ||
             split_kind("aligned-", Condition::kAligned)) {
  } else if (name.rfind("agent-", 0) == 0 && name.size() > 6 && name.size() < 16 &&
             name.find_first_not_of("0123456789", 6) == std::string::npos) {
    c.kind = Condition::kAgent;
    c.simulations = static_cast<uint32_t>(std::stoul(name.substr(6)));
    if (c.simulations == 0)
      throw sim::InputError("unknown condition '" + name + "' (agent-S needs S > 0)");
  } else {
    throw sim::InputError(
        "unknown condition '" + name +
        "' (known: global, hidden, neglected-K-seen, neglected-K-unseen, aligned-K-seen, "
        "aligned-K-unseen for K = 1..3, agent-S, all)");
  }
  return c;
}

bool in_population(const Condition& c, const sim::Trajectory& tr, int t) {
  const bool seen = tr.seen[static_cast<size_t>(t)] != 0;
  switch (c.kind) {
    case Condition::kGlobal:
      return true;
    case Condition::kAgent:
      return tr.simulations == c.simulations;
    case Condition::kHidden:
      return !seen;
    case Condition::kNeglected:
    case Condition::kAligned:
      return seen == c.seen;
  }
  return false;
}

bool place_objects(const Condition& c, DistractorRule rule, const sim::Map& map,
                   const sim::Trajectory& tr, int t, const StepContext& ctx, sim::Rng& rng,
                   Objects* out) {
  const int current = tr.positions[static_cast<size_t>(t)];
  auto allowed = [&](int cell) {
    if (cell == tr.target || cell == current) return false;
    return rule == DistractorRule::kAnyFree || !ctx.visited[static_cast<size_t>(cell)];
  };
  // Cell pools for the condition's classes, each in increasing index order.
  std::vector<int> any, special, never;
  for (int cell : map.free_cells()) {
    if (!allowed(cell)) continue;
    const size_t i = static_cast<size_t>(cell);
    any.push_back(cell);
    if (!ctx.viewed[i]) never.push_back(cell);
    switch (c.kind) {
      case Condition::kHidden:
        if (ctx.viewed[i]) special.push_back(cell);
        break;
      case Condition::kNeglected:
        if (ctx.window_viewed[i]) special.push_back(cell);
        break;
      case Condition::kAligned:
        if (ctx.future[i]) special.push_back(cell);
        break;
      default:
        break;
    }
  }
  std::vector<int> taken;
  taken.reserve(kDistractors);
  bool ok = false;
  switch (c.kind) {
    case Condition::kGlobal:
    case Condition::kAgent:
      ok = draw(any, kDistractors, rng, taken);
      break;
    case Condition::kHidden:
      ok = draw(special, kDistractors, rng, taken);
      break;
    case Condition::kNeglected:
    case Condition::kAligned:
      ok = draw(special, c.k, rng, taken) && draw(never, kDistractors - c.k, rng, taken);
      break;
  }
  if (!ok) return false;
  out->cells[0] = tr.target;
  for (int i = 0; i < kDistractors; ++i)
    out->cells[static_cast<size_t>(i) + 1] = taken[static_cast<size_t>(i)];
  for (int i = kObjects - 1; i > 0; --i) {
    const int j = static_cast<int>(rng.below(static_cast<uint32_t>(i + 1)));
    std::swap(out->cells[static_cast<size_t>(i)], out->cells[static_cast<size_t>(j)]);
  }
  return true;
}

void encode(const sim::Map& map, const sim::Trajectory& tr, int t, const Objects& objects,
            float* out) {
  const int n = map.cells();
  std::memset(out, 0, sizeof(float) * static_cast<size_t>(kPlanes) * static_cast<size_t>(n));
  auto plane = [&](int p) { return out + static_cast<size_t>(p) * static_cast<size_t>(n); };
  if (t > 0) {
    float* a = plane(kActionPlane + tr.actions[static_cast<size_t>(t) - 1]);
    std::fill(a, a + n, 1.0f);
  }
  for (int i = 0; i < kObjects; ++i)
    plane(kObjectPlane + i)[objects.cells[static_cast<size_t>(i)]] = 1.0f;
  for (int k = 1; k <= kHistory && t - k >= 0; ++k) {
    plane(kPastPlane + k - 1)[tr.positions[static_cast<size_t>(t - k)]] = 1.0f;
  }
  float* w = plane(kWallPlane);
  for (int c = 0; c < n; ++c) w[c] = map.wall(c) ? 1.0f : 0.0f;
  plane(kCurrentPlane)[tr.positions[static_cast<size_t>(t)]] = 1.0f;
}

}  // namespace tom::sps
