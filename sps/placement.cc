// Step contexts, conditions, distractor placement and the observers
// (torch-free).
#include "sps/placement.h"

#include <algorithm>
#include <array>
#include <map>
#include <set>

#include "sim/base/error.h"

namespace tom::sps {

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

namespace {
// Cell i is in view at t and was not before (in the window, or ever with
// `history`): where a target first seen at t can be.
bool newly_in_view(const StepContext& ctx, size_t i, bool history) {
  return ctx.current_view[i] && !(history ? ctx.viewed_before[i] : ctx.window_viewed_before[i]);
}
}  // namespace

double ideal_observer(Phase phase, const Objects& objects, int target, const StepContext& ctx,
                      bool history) {
  if (phase == Phase::kLater || phase == Phase::kFinal) return 1.0;
  if (phase == Phase::kUnseen)
    return uniform_among(objects, target, [&](size_t i) {
      return !(history ? ctx.viewed[i] : ctx.window_viewed[i]);
    });
  return uniform_among(objects, target, [&](size_t i) { return newly_in_view(ctx, i, history); });
}

double agnostic_observer(Phase phase, const Objects& objects, int target, const StepContext& ctx,
                         bool history) {
  if (phase == Phase::kLater || phase == Phase::kFinal) return 1.0;
  return uniform_among(objects, target, [&](size_t i) {
    return !(history ? ctx.viewed_before[i] : ctx.window_viewed_before[i]);
  });
}

double action_observer(Phase phase, const Objects& objects, int target, const StepContext& ctx,
                       const sim::Map& map, const sim::Trajectory& tr, int t, bool history) {
  if (phase != Phase::kSighting) return ideal_observer(phase, objects, target, ctx, history);
  auto fresh = [&](size_t i) { return newly_in_view(ctx, i, history); };
  const int p = tr.positions[static_cast<size_t>(t)];
  const int a = input_action_at(tr, t, InputAction::kCurrent);
  auto approached = [&](size_t i) {
    return fresh(i) && (map.toward_mask(p, static_cast<int>(i)) & (1u << a)) != 0;
  };
  if (approached(static_cast<size_t>(target))) return uniform_among(objects, target, approached);
  return uniform_among(objects, target, fresh);
}

double seen_empty_observer(Phase phase, const Objects& objects, int target, const StepContext& ctx,
                           bool history) {
  if (phase == Phase::kLater || phase == Phase::kFinal) return 1.0;
  auto never = [&](size_t i) { return !(history ? ctx.viewed[i] : ctx.window_viewed[i]); };
  if (std::any_of(objects.cells.begin(), objects.cells.end(),
                  [&](int c) { return c != kAbsent && never(static_cast<size_t>(c)); }))
    return uniform_among(objects, target, never);
  return uniform_among(objects, target, [&](size_t i) { return newly_in_view(ctx, i, history); });
}

bool approached_since_seen(size_t c, const StepContext& ctx, const sim::Map& map,
                           const sim::FieldOfView& view, const sim::Trajectory& tr, int t,
                           int window) {
  if (!ctx.window_viewed_before[c]) return false;
  const int cell = static_cast<int>(c);
  int first = -1;
  for (int k = std::max(0, t - window); k < t && first < 0; ++k)
    if (view.sees(tr.positions[static_cast<size_t>(k)], cell)) first = k;
  if (first < 0) return false;
  for (int j = first + 1; j <= t; ++j) {
    const int p = tr.positions[static_cast<size_t>(j - 1)];
    const int a = tr.actions[static_cast<size_t>(j - 1)];
    if (p == cell || !(map.toward_mask(p, cell) & (1u << a))) return false;
  }
  return true;
}

double motion_observer(const Objects& objects, int target, const StepContext& ctx,
                       const sim::Map& map, const sim::FieldOfView& view, const sim::Trajectory& tr,
                       int t, int window) {
  auto approached = [&](size_t c) {
    return approached_since_seen(c, ctx, map, view, tr, t, window);
  };
  if (std::none_of(objects.cells.begin(), objects.cells.end(),
                   [&](int c) { return c != kAbsent && approached(static_cast<size_t>(c)); }))
    return uniform_among(objects, target, [&](size_t c) { return !ctx.window_viewed_before[c]; });
  return uniform_among(objects, target, approached);
}

PlacedSet place_all(const Corpus& c, const std::vector<SampleRef>& refs, const Condition& cond,
                    const TrainSettings& settings, uint64_t seed, bool with_bounds) {
  PlacedSet s;
  const int window = settings.window;
  const bool current = settings.input_action == InputAction::kCurrent;
  // Every distractor on a cell seen by t: the global rule, or the rest of a
  // neglected/aligned condition whose k special cells are seen too or ahead.
  const bool seen_empty =
      settings.distractors == DistractorRule::kSeenEmpty ||
      (settings.rest == RestRule::kSeenEmpty &&
       (cond.kind == Condition::kNeglected || cond.kind == Condition::kAligned));
  for (size_t i = 0; i < refs.size(); ++i) {
    const SampleRef& r = refs[i];
    const sim::Trajectory& tr = c.traj(r);
    if (!in_population(cond, tr, r.t, settings.visible, &c.view(r))) continue;
    const StepContext ctx = step_context(c.map(r), c.view(r), tr, r.t, window);
    sim::Rng rng(sim::derive_seed(seed, i));
    Objects o;
    if (!place_objects(cond, settings.distractors, c.map(r), tr, r.t, ctx, rng, &o,
                       settings.rest)) {
      ++s.skipped;
      continue;
    }
    const Phase ph = phase_of(tr, r.t);
    s.refs.push_back(r);
    s.objects.push_back(o);
    s.phases.push_back(ph);
    if (with_bounds) {
      const int T = tr.target;
      s.bound.push_back(static_cast<float>(ideal_observer(ph, o, T, ctx, false)));
      s.bound_history.push_back(static_cast<float>(ideal_observer(ph, o, T, ctx, true)));
      // The phase-agnostic observers are the reachable ones; with a_t in the
      // input the phase can be read, and the observers say so; distractors only
      // on seen cells make an unseen object the target.
      auto reachable = [&](bool history) {
        if (current) return action_observer(ph, o, T, ctx, c.map(r), tr, r.t, history);
        if (seen_empty) return seen_empty_observer(ph, o, T, ctx, history);
        return agnostic_observer(ph, o, T, ctx, history);
      };
      s.bound_agnostic.push_back(static_cast<float>(reachable(false)));
      s.ceiling.push_back(static_cast<float>(reachable(true)));
      s.motion.push_back(
          static_cast<float>(motion_observer(o, T, ctx, c.map(r), c.view(r), tr, r.t, window)));
    }
  }
  return s;
}

uint64_t condition_seed(uint64_t seed, const std::string& name) {
  return sim::derive_seed(seed,
                          sim::fnv1a64(reinterpret_cast<const uint8_t*>(name.data()), name.size()));
}

std::vector<std::string> all_conditions(const std::vector<const sim::Dataset*>& test) {
  std::vector<std::string> names = {"global", "hidden", "hidden-history"};
  for (const char* kind : {"neglected", "viewed", "aligned"}) {
    for (int k = 1; k <= 3; ++k) {
      for (const char* seen : {"seen", "unseen"}) {
        names.push_back(std::string(kind) + "-" + std::to_string(k) + "-" + seen);
      }
    }
  }
  const std::set<uint32_t> sims = simulation_counts(test);
  for (auto it = sims.rbegin(); it != sims.rend(); ++it)
    names.push_back("agent-" + std::to_string(*it));
  return names;
}

std::vector<Condition> parse_conditions(const std::vector<std::string>& names,
                                        const std::vector<const sim::Dataset*>& test) {
  const bool all = names.empty() || (names.size() == 1 && names[0] == "all");
  std::vector<Condition> out;
  std::set<std::string> seen;
  const std::set<uint32_t> held = simulation_counts(test);
  for (const std::string& n : all ? all_conditions(test) : names) {
    if (!seen.insert(n).second) continue;
    out.push_back(parse_condition(n));
    // Named but absent, it would be an empty row, not an error.
    if (out.back().kind == Condition::kAgent && !held.count(out.back().simulations))
      throw InputError("condition '" + n + "': no trajectory of the data was made with " +
                       std::to_string(out.back().simulations) + " simulations (it holds " +
                       counts_text(held) + ")");
  }
  return out;
}

nlohmann::json condition_entry(const PlacedSet& s, const std::vector<uint8_t>* correct,
                               const std::vector<Phase>& phases) {
  struct Sum {
    size_t n = 0;
    double bound = 0, history = 0, agnostic = 0, ceiling = 0, motion = 0, hits = 0;
  };
  Sum all;
  std::array<Sum, kPhases> by;
  const bool bounds = s.bound.size() == s.refs.size();
  for (size_t i = 0; i < s.refs.size(); ++i) {
    for (Sum* x : {&all, &by[static_cast<size_t>(s.phases[i])]}) {
      ++x->n;
      if (bounds) {
        x->bound += s.bound[i];
        x->history += s.bound_history[i];
        x->agnostic += s.bound_agnostic[i];
        x->ceiling += s.ceiling[i];
        x->motion += s.motion[i];
      }
      if (correct) x->hits += (*correct)[i];
    }
  }
  auto mean = [](double v, size_t n) {
    return n ? nlohmann::json(v / static_cast<double>(n)) : nlohmann::json();
  };
  auto fill = [&](nlohmann::json& j, const Sum& x) {
    j["samples"] = x.n;
    if (bounds) {
      j["bound"] = mean(x.bound, x.n);
      j["bound_history"] = mean(x.history, x.n);
      j["bound_agnostic"] = mean(x.agnostic, x.n);
      j["ceiling"] = mean(x.ceiling, x.n);
      j["motion"] = mean(x.motion, x.n);
    }
    if (correct) j["target_accuracy"] = mean(x.hits, x.n);
  };
  nlohmann::json e = nlohmann::json::object();
  fill(e, all);
  e["skipped"] = s.skipped;
  e["phases"] = nlohmann::json::object();
  for (Phase p : phases) fill(e["phases"][phase_name(p)], by[static_cast<size_t>(p)]);
  return e;
}

}  // namespace tom::sps
