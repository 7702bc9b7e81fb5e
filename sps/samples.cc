// Corpus checks, condition placement and the ideal-observer bound (torch-free).
#include "sps/samples.h"

#include <algorithm>
#include <array>
#include <map>
#include <set>

#include "sim/base/error.h"

namespace tom::sps {

Corpus make_corpus(const std::vector<const sim::Dataset*>& data, const std::string& what) {
  if (data.empty()) throw InputError(what + ": no dataset given");
  Corpus c;
  c.data = data;
  for (size_t i = 0; i < data.size(); ++i) {
    const sim::Dataset* d = data[i];
    const std::string where = what + " dataset " + std::to_string(i + 1);
    if (d == nullptr) throw InputError(where + ": null dataset");
    if (d->maps.empty() || d->trajectories.empty())
      throw InputError(where + ": no maps or no trajectories");
    for (const sim::Map& m : d->maps) {
      if (c.cells == 0) {
        c.height = m.height();
        c.width = m.width();
        c.cells = m.cells();
      } else if (m.height() != c.height || m.width() != c.width) {
        throw InputError(where + ": map size " + std::to_string(m.height()) + "x" +
                         std::to_string(m.width()) + " differs from " + std::to_string(c.height) +
                         "x" + std::to_string(c.width));
      }
    }
    std::vector<sim::FieldOfView> views;
    views.reserve(d->maps.size());
    for (const sim::Map& m : d->maps) views.emplace_back(m, d->settings.view);
    c.views.push_back(std::move(views));
    c.any_beliefs = c.any_beliefs || d->has_beliefs();
    const int cap = d->settings.episode.step_cap;
    c.step_cap = c.step_cap == 0 ? cap : std::min(c.step_cap, cap);
    for (size_t j = 0; j < d->trajectories.size(); ++j) {
      const sim::Trajectory& tr = d->trajectories[j];
      const std::string at = where + " trajectory " + std::to_string(j);
      if (tr.map >= d->maps.size()) throw InputError(at + ": map index out of range");
      const sim::Map& m = d->maps[tr.map];
      const size_t steps = tr.actions.size();
      if (tr.positions.size() != steps + 1 || tr.seen.size() < steps)
        throw InputError(at + ": inconsistent lengths");
      if (d->has_beliefs() && tr.beliefs.size() != (steps + 1) * static_cast<size_t>(m.cells())) {
        throw InputError(at + ": belief size does not match the steps");
      }
      if (tr.target < 0 || tr.target >= m.cells() || m.wall(tr.target))
        throw InputError(at + ": bad target cell");
      for (int16_t p : tr.positions) {
        if (p < 0 || p >= m.cells() || m.wall(p))
          throw InputError(at + ": position off the free cells");
      }
      for (uint8_t a : tr.actions) {
        if (a >= sim::kNumActions) throw InputError(at + ": action out of range");
      }
    }
  }
  return c;
}

std::set<uint32_t> simulation_counts(const std::vector<const sim::Dataset*>& test) {
  std::set<uint32_t> sims;
  for (const sim::Dataset* d : test) {
    if (d == nullptr) continue;
    for (const sim::Trajectory& tr : d->trajectories) sims.insert(tr.simulations);
  }
  return sims;
}

std::string counts_text(const std::set<uint32_t>& counts) {
  std::string s;
  for (uint32_t n : counts) s += (s.empty() ? "" : ", ") + std::to_string(n);
  return s;
}

void check_min_history(const Corpus& c, int min_history, const std::string& what) {
  if (c.step_cap > 0 && min_history > c.step_cap)
    throw InputError(what + ": min_history must be <= the data's step cap (" +
                     std::to_string(c.step_cap) + "): no sample has " +
                     std::to_string(min_history) + " past steps");
}

void check_window(const Corpus& c, int window, const std::string& what) {
  if (window < 1 || window > kMaxWindow || (c.step_cap > 0 && window > c.step_cap)) {
    throw InputError(
        what + ": window must be in 1.." +
        std::to_string(std::min(kMaxWindow, c.step_cap > 0 ? c.step_cap : kMaxWindow)) +
        " (the data's step cap is " + std::to_string(c.step_cap) + "), got " +
        std::to_string(window));
  }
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

uint32_t first_simulations(const Corpus& c) {
  const auto& sims = c.data.front()->settings.simulations;
  return sims.empty() ? c.data.front()->trajectories.front().simulations
                      : static_cast<uint32_t>(sims.front());
}

EvalPools eval_pools(const Corpus& c, const SampleOptions& opt, uint32_t train_simulations) {
  bool has_train_sims = false;
  for (const sim::Dataset* d : c.data) {
    for (const sim::Trajectory& tr : d->trajectories)
      has_train_sims |= tr.simulations == train_simulations;
  }
  EvalPools p;
  p.base_simulations = has_train_sims ? train_simulations : 0;
  for (size_t i = 0; i < c.data.size(); ++i) {
    append_samples(*c.data[i], static_cast<int>(i), opt, p.base_simulations, &p.base);
    append_samples(*c.data[i], static_cast<int>(i), opt, 0, &p.every);
  }
  return p;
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

std::vector<Phase> parse_phases(const std::vector<std::string>& names) {
  std::vector<Phase> out;
  const bool all = names.empty() || (names.size() == 1 && names[0] == "all");
  if (all) {
    for (int i = 0; i < kPhases; ++i) out.push_back(static_cast<Phase>(i));
    return out;
  }
  for (const std::string& n : names) {
    const Phase p = parse_phase(n);
    if (std::find(out.begin(), out.end(), p) == out.end()) out.push_back(p);
  }
  std::sort(out.begin(), out.end());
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
