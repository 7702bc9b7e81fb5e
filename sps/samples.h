// Samples: which steps of which trajectories an SPS call uses, their labels
// and phases, and the corpus of datasets they come from. Torch-free; pure
// functions of their arguments; thread-safe. Private to sps/ (the public API
// is api.h).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "sim/dataset.h"
#include "sim/view.h"
#include "sps/api.h"

namespace tom::sps {

// One sample: step t of trajectory `traj` of dataset `dataset`. t = T (the
// actor on the target) only with SampleOptions::include_final.
struct SampleRef {
  int32_t dataset = 0;
  int32_t traj = 0;
  int32_t t = 0;
};

// Which steps of a trajectory become samples, and how far back the input looks.
struct SampleOptions {
  int min_history = 0;        // keep t >= min_history
  bool include_final = true;  // add t = T of trajectories that reached the target
  int window = kDefaultWindow;
  SampleSet sample_set = SampleSet::kEvery;
};
SampleOptions sample_options(const TrainSettings& s);

// Appends the samples of every trajectory of `d` whose simulation count is
// `simulations` (0 = any).
void append_samples(const sim::Dataset& d, int dataset_index, const SampleOptions& opt,
                    uint32_t simulations, std::vector<SampleRef>* out);

// Labels of step t: a_t and p_{t+1}, or "stay" and p_T at t = T. With the
// input holding a_t (InputAction::kCurrent) the next pair: a_{t+1}, p_{t+2}.
int action_label(const sim::Trajectory& tr, int t, InputAction input = InputAction::kPrevious);
int position_label(const sim::Trajectory& tr, int t, InputAction input = InputAction::kPrevious);
// The action the input's action planes show at step t: a_{t-1} (-1 at t = 0)
// or a_t ("stay" at t = T).
int input_action_at(const sim::Trajectory& tr, int t, InputAction input);

// Where the sample stands relative to the actor's first sight of the target.
enum class Phase : uint8_t { kUnseen = 0, kSighting = 1, kLater = 2, kFinal = 3 };
constexpr int kPhases = 4;
const char* phase_name(Phase p);             // "unseen", "sighting", "later", "final"
Phase parse_phase(const std::string& name);  // throws InputError listing the names
// A step on the target is `final`: t = T, and with planner.pad_to every
// step the actor stays there.
Phase phase_of(const sim::Trajectory& tr, int t);

// The datasets of one call with a field of view per map. Holds pointers
// (not owned) that must outlive it. Read-only after make_corpus: thread-safe.
struct Corpus {
  std::vector<const sim::Dataset*> data;
  std::vector<std::vector<sim::FieldOfView>> views;  // [dataset][map]
  int height = 0, width = 0, cells = 0;
  int step_cap = 0;  // the smallest step cap among the datasets
  bool any_beliefs = false;

  const sim::Trajectory& traj(const SampleRef& r) const {
    return data[static_cast<size_t>(r.dataset)]->trajectories[static_cast<size_t>(r.traj)];
  }
  const sim::Map& map(const SampleRef& r) const {
    return data[static_cast<size_t>(r.dataset)]->maps[traj(r).map];
  }
  const sim::FieldOfView& view(const SampleRef& r) const {
    return views[static_cast<size_t>(r.dataset)][traj(r).map];
  }
  bool has_beliefs(const SampleRef& r) const {
    return data[static_cast<size_t>(r.dataset)]->has_beliefs();
  }
};

// Checks every trajectory against its map so that later indexing is safe;
// `what` names the call in errors. Throws InputError.
Corpus make_corpus(const std::vector<const sim::Dataset*>& data, const std::string& what);

// Throws InputError if `window` does not fit the data (1..step cap).
void check_window(const Corpus& c, int window, const std::string& what);
// InputError if no sample of `c` can have `min_history` past steps (more
// than its step cap): the result would be empty rather than wrong.
void check_min_history(const Corpus& c, int min_history, const std::string& what);

// The sample lists eval and bound use: `base` holds the trajectories of the
// training actor (`train_simulations`, or all if absent from the data),
// `every` all of them.
struct EvalPools {
  std::vector<SampleRef> base, every;
  uint32_t base_simulations = 0;
};
EvalPools eval_pools(const Corpus& c, const SampleOptions& opt, uint32_t train_simulations);
// The training actor's simulations when a caller names none: the first count
// in the first dataset's settings, else its first trajectory's.
uint32_t first_simulations(const Corpus& c);

// Parses phase names ("all" or empty = every one).
std::vector<Phase> parse_phases(const std::vector<std::string>& names);

}  // namespace tom::sps
