#include "sps/encoding.h"

#include <algorithm>
#include <cstring>

#include "sim/base/error.h"

namespace tom::sps {

namespace {
// derive_seed stream of the one-per-trajectory draw.
constexpr uint64_t kOneSampleStream = 0x6f6e6573616d706cULL;
}  // namespace

SampleOptions sample_options(const TrainSettings& s) {
  return SampleOptions{s.min_history, s.include_final, s.window, s.sample_set};
}

void append_samples(const sim::Dataset& d, int dataset_index, const SampleOptions& opt,
                    uint32_t simulations, std::vector<SampleRef>* out) {
  const int first =
      std::max({0, opt.min_history, opt.sample_set == SampleSet::kFullWindow ? opt.window : 0});
  for (size_t j = 0; j < d.trajectories.size(); ++j) {
    const sim::Trajectory& tr = d.trajectories[j];
    if (simulations != 0 && tr.simulations != simulations) continue;
    const int last = opt.include_final && tr.reached ? tr.steps() : tr.steps() - 1;
    if (first > last) continue;
    if (opt.sample_set == SampleSet::kOnePerTrajectory) {
      // From the data alone, so train, eval and bound draw the same step.
      sim::Rng rng(sim::derive_seed(sim::derive_seed(d.settings.seed, kOneSampleStream), j));
      const int t = first + static_cast<int>(rng.below(static_cast<uint32_t>(last - first + 1)));
      out->push_back(SampleRef{dataset_index, static_cast<int32_t>(j), t});
      continue;
    }
    for (int t = first; t <= last; ++t) {
      out->push_back(SampleRef{dataset_index, static_cast<int32_t>(j), t});
    }
  }
}

int action_label(const sim::Trajectory& tr, int t, InputAction input) {
  const int next = input == InputAction::kCurrent ? t + 1 : t;
  return next < tr.steps() ? static_cast<int>(tr.actions[static_cast<size_t>(next)])
                           : static_cast<int>(sim::kStay);
}

int position_label(const sim::Trajectory& tr, int t, InputAction input) {
  const int next = input == InputAction::kCurrent ? t + 2 : t + 1;
  return tr.positions[static_cast<size_t>(std::min(next, tr.steps()))];
}

int input_action_at(const sim::Trajectory& tr, int t, InputAction input) {
  if (input == InputAction::kCurrent)
    return t < tr.steps() ? static_cast<int>(tr.actions[static_cast<size_t>(t)])
                          : static_cast<int>(sim::kStay);
  return t > 0 ? static_cast<int>(tr.actions[static_cast<size_t>(t) - 1]) : -1;
}

const char* phase_name(Phase p) {
  switch (p) {
    case Phase::kUnseen:
      return "unseen";
    case Phase::kSighting:
      return "sighting";
    case Phase::kLater:
      return "later";
    case Phase::kFinal:
      return "final";
  }
  return "?";
}

Phase parse_phase(const std::string& name) {
  for (int i = 0; i < kPhases; ++i) {
    if (name == phase_name(static_cast<Phase>(i))) return static_cast<Phase>(i);
  }
  throw InputError("unknown phase '" + name + "' (expected unseen, sighting, later or final)");
}

namespace {
bool seen_at(const sim::Trajectory& tr, int t) {
  if (t < 0) return false;
  if (static_cast<size_t>(t) < tr.seen.size()) return tr.seen[static_cast<size_t>(t)] != 0;
  return tr.reached;  // t = T without a stored flag: on the target iff reached
}
}  // namespace

Phase phase_of(const sim::Trajectory& tr, int t) {
  if (t >= tr.steps() || tr.positions[static_cast<size_t>(t)] == tr.target) return Phase::kFinal;
  if (!seen_at(tr, t)) return Phase::kUnseen;
  return seen_at(tr, t - 1) ? Phase::kLater : Phase::kSighting;
}

StepContext step_context(const sim::Map& map, const sim::FieldOfView& view,
                         const sim::Trajectory& tr, int t, int window) {
  const size_t n = static_cast<size_t>(map.cells());
  StepContext c;
  for (auto* v : {&c.visited, &c.viewed, &c.viewed_before, &c.window_viewed,
                  &c.window_viewed_before, &c.window_stood, &c.current_view, &c.future}) {
    v->assign(n, 0);
  }
  const int current = tr.positions[static_cast<size_t>(t)];
  for (int s = 0; s <= t; ++s) {
    const int p = tr.positions[static_cast<size_t>(s)];
    c.visited[static_cast<size_t>(p)] = 1;
    const bool in_window = s >= t - window;
    if (in_window && s < t && p != current) c.window_stood[static_cast<size_t>(p)] = 1;
    for (int v : view.visible(p)) {
      const size_t i = static_cast<size_t>(v);
      c.viewed[i] = 1;
      if (s < t) c.viewed_before[i] = 1;
      if (in_window) c.window_viewed[i] = 1;
      if (in_window && s < t) c.window_viewed_before[i] = 1;
      if (s == t) c.current_view[i] = 1;
    }
  }
  for (size_t s = static_cast<size_t>(t) + 1; s < tr.positions.size(); ++s) {
    c.future[static_cast<size_t>(tr.positions[s])] = 1;
  }
  return c;
}

namespace {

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

bool in_population(const Condition& c, const sim::Trajectory& tr, int t, VisibleRule visible,
                   const sim::FieldOfView* view) {
  const bool ever = phase_of(tr, t) != Phase::kUnseen;
  const bool seen = visible == VisibleRule::kInView && view
                        ? view->sees(tr.positions[static_cast<size_t>(t)], tr.target)
                        : ever;
  switch (c.kind) {
    case Condition::kGlobal:
      return true;
    case Condition::kAgent:
      return tr.simulations == c.simulations;
    case Condition::kHidden:
    case Condition::kHiddenHistory:
      return !ever;
    case Condition::kNeglected:
    case Condition::kViewed:
    case Condition::kAligned:
      return seen == c.seen;
  }
  return false;
}

namespace {

// A cell a condition reserves for its own distractors (hidden: viewed in the
// window; neglected: stood on in the window; aligned: ahead), or false.
bool special_cell(const Condition& c, const StepContext& ctx, size_t i) {
  switch (c.kind) {
    case Condition::kHidden:
    case Condition::kViewed:
      return ctx.window_viewed[i] != 0;
    case Condition::kHiddenHistory:
      return ctx.viewed[i] != 0;
    case Condition::kNeglected:
      return ctx.window_stood[i] != 0;
    case Condition::kAligned:
      return ctx.future[i] != 0;
    default:
      return false;
  }
}

// Cell pools for a condition's classes, each in increasing index order: `any`
// under the distractor rule, `special` the condition's own cells (which
// override the rule), `never` cells never in view under the rule.
struct Pools {
  std::vector<int> any, special, never;
};

Pools cell_pools(const Condition& c, DistractorRule rule, const sim::Map& map,
                 const sim::Trajectory& tr, int t, const StepContext& ctx) {
  const int current = tr.positions[static_cast<size_t>(t)];
  Pools p;
  for (int cell : map.free_cells()) {
    if (cell == tr.target || cell == current) continue;
    const size_t i = static_cast<size_t>(cell);
    const bool by_rule = rule == DistractorRule::kAnyFree     ? true
                         : rule == DistractorRule::kSeenEmpty ? ctx.viewed[i] != 0
                                                              : !ctx.visited[i];
    if (by_rule) p.any.push_back(cell);
    if (by_rule && !ctx.viewed[i]) p.never.push_back(cell);
    if (special_cell(c, ctx, i)) p.special.push_back(cell);
  }
  return p;
}

}  // namespace

bool place_objects(const Condition& c, DistractorRule rule, const sim::Map& map,
                   const sim::Trajectory& tr, int t, const StepContext& ctx, sim::Rng& rng,
                   Objects* out, RestRule rest) {
  Pools pools = cell_pools(c, rule, map, tr, t, ctx);
  std::vector<int>&any = pools.any, &special = pools.special, &never = pools.never;
  std::vector<int> taken;
  taken.reserve(kDistractors);
  // Objects placed beside the target: 3, or only the condition's k.
  const int rest_count = rest == RestRule::kAbsent && c.kind != Condition::kGlobal &&
                                 c.kind != Condition::kAgent && c.kind != Condition::kHidden &&
                                 c.kind != Condition::kHiddenHistory
                             ? 0
                             : kDistractors - c.k;
  bool ok = false;
  switch (c.kind) {
    case Condition::kGlobal:
    case Condition::kAgent:
      ok = draw(any, kDistractors, rng, taken);
      break;
    case Condition::kHidden:
    case Condition::kHiddenHistory:
      ok = draw(special, kDistractors, rng, taken);
      break;
    case Condition::kViewed:
      ok = draw(special, c.k, rng, taken) && draw(never, rest_count, rng, taken);
      break;
    case Condition::kNeglected:
    case Condition::kAligned:
      // The rest on seen cells only, if the reading says so.
      if (rest == RestRule::kSeenEmpty)
        any.erase(std::remove_if(any.begin(), any.end(),
                                 [&](int cell) { return !ctx.viewed[static_cast<size_t>(cell)]; }),
                  any.end());
      // The rest at random, but not in the special cells: exactly k are there.
      any.erase(std::remove_if(any.begin(), any.end(),
                               [&](int cell) {
                                 return std::binary_search(special.begin(), special.end(), cell);
                               }),
                any.end());
      ok = draw(special, c.k, rng, taken) && draw(any, rest_count, rng, taken);
      break;
  }
  if (!ok) return false;
  out->cells[0] = tr.target;
  for (int i = 0; i < kDistractors; ++i)
    out->cells[static_cast<size_t>(i) + 1] =
        static_cast<size_t>(i) < taken.size() ? taken[static_cast<size_t>(i)] : kAbsent;
  for (int i = kObjects - 1; i > 0; --i) {
    const int j = static_cast<int>(rng.below(static_cast<uint32_t>(i + 1)));
    std::swap(out->cells[static_cast<size_t>(i)], out->cells[static_cast<size_t>(j)]);
  }
  return true;
}

void encode(const sim::Map& map, const sim::Trajectory& tr, int t, const Objects& objects,
            int window, float* out, InputAction input) {
  const int n = map.cells();
  std::memset(out, 0,
              sizeof(float) * static_cast<size_t>(planes_for(window)) * static_cast<size_t>(n));
  auto plane = [&](int p) { return out + static_cast<size_t>(p) * static_cast<size_t>(n); };
  if (const int act = input_action_at(tr, t, input); act >= 0) {
    float* a = plane(kActionPlane + act);
    std::fill(a, a + n, 1.0f);
  }
  for (int i = 0; i < kObjects; ++i)
    if (objects.cells[static_cast<size_t>(i)] != kAbsent)
      plane(kObjectPlane + i)[objects.cells[static_cast<size_t>(i)]] = 1.0f;
  for (int k = 1; k <= window && t - k >= 0; ++k) {
    plane(kPastPlane + k - 1)[tr.positions[static_cast<size_t>(t - k)]] = 1.0f;
  }
  float* w = plane(wall_plane(window));
  for (int c = 0; c < n; ++c) w[c] = map.wall(c) ? 1.0f : 0.0f;
  plane(current_plane(window))[tr.positions[static_cast<size_t>(t)]] = 1.0f;
}

int symmetry_count(int height, int width) {
  return height == width ? 8 : 4;
}

namespace {
// Symmetry `sym` on a displacement (dr, dc): 0 identity, 1 half turn, 2 flip
// rows, 3 flip columns (the four of any rectangle), then for squares 4
// transpose, 5 anti-transpose, 6 and 7 the quarter turns.
void transform_vector(int sym, int dr, int dc, int* odr, int* odc) {
  switch (sym) {
    case 1:
      *odr = -dr;
      *odc = -dc;
      return;
    case 2:
      *odr = -dr;
      *odc = dc;
      return;
    case 3:
      *odr = dr;
      *odc = -dc;
      return;
    case 4:
      *odr = dc;
      *odc = dr;
      return;
    case 5:
      *odr = -dc;
      *odc = -dr;
      return;
    case 6:
      *odr = dc;
      *odc = -dr;
      return;
    case 7:
      *odr = -dc;
      *odc = dr;
      return;
    default:
      *odr = dr;
      *odc = dc;
      return;
  }
}
}  // namespace

int transform_cell(int sym, int height, int width, int cell) {
  const int r = cell / width, c = cell % width;
  // Work on doubled coordinates about the centre so every symmetry is linear.
  int dr = 2 * r - (height - 1), dc = 2 * c - (width - 1), odr = 0, odc = 0;
  transform_vector(sym, dr, dc, &odr, &odc);
  const int nr = (odr + (height - 1)) / 2, nc = (odc + (width - 1)) / 2;
  return nr * width + nc;
}

int transform_action(int sym, int action) {
  int odr = 0, odc = 0;
  transform_vector(sym, sim::kActionDRow[static_cast<size_t>(action)],
                   sim::kActionDCol[static_cast<size_t>(action)], &odr, &odc);
  for (int a = 0; a < sim::kNumActions; ++a) {
    if (sim::kActionDRow[static_cast<size_t>(a)] == odr &&
        sim::kActionDCol[static_cast<size_t>(a)] == odc)
      return a;
  }
  return action;
}

void transform_cells(int sym, int height, int width, float* v, float* scratch) {
  if (sym == 0) return;
  const int n = height * width;
  std::copy(v, v + n, scratch);
  for (int c = 0; c < n; ++c) v[transform_cell(sym, height, width, c)] = scratch[c];
}

void transform_input(int sym, int height, int width, int planes, float* x, float* scratch) {
  if (sym == 0) return;
  const size_t n = static_cast<size_t>(height) * static_cast<size_t>(width);
  std::copy(x, x + n * static_cast<size_t>(planes), scratch);
  for (int a = 0; a < sim::kNumActions; ++a) {
    const float* from = scratch + static_cast<size_t>(kActionPlane + a) * n;
    std::copy(from, from + n, x + static_cast<size_t>(kActionPlane + transform_action(sym, a)) * n);
  }
  std::vector<int> to(n);
  for (size_t c = 0; c < n; ++c) to[c] = transform_cell(sym, height, width, static_cast<int>(c));
  for (int p = kObjectPlane; p < planes; ++p) {
    const float* from = scratch + static_cast<size_t>(p) * n;
    float* dst = x + static_cast<size_t>(p) * n;
    for (size_t c = 0; c < n; ++c) dst[to[c]] = from[c];
  }
}

}  // namespace tom::sps
