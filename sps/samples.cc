// Sample lists, labels, phases and corpus checks (torch-free).
#include "sps/samples.h"

#include <algorithm>
#include <set>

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

}  // namespace tom::sps
