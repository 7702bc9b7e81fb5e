// Public API of the Social Perception System (SPEC §4–5): training and
// evaluation of the observer network. Torch-free on purpose: the trainer
// worker, the CLI and the coordinator include this header without pulling in
// LibTorch. Everything here throws tom::InputError on bad user input
// (the message names the setting or file), tom::IoError when a checkpoint or
// model cannot be written, and other exceptions on runtime failures.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "sim/dataset.h"
#include "sim/setting_spec.h"

namespace tom::sps {

// Which heads the network has: `bel` adds the belief head to `nobel`.
enum class Arch : uint8_t { kBel = 0, kNobel = 1 };
// How the L1/L2 penalties are normalised over the weight tensors:
// sum of all |w|; mean over all weights; or the sum over layers of each
// layer's mean.
enum class RegReduction : uint8_t { kSum = 0, kMean = 1, kLayerMean = 2 };
// Where distractors may go: `avoid-visited` excludes the target and every
// cell the actor stood on up to step t; `any-free` only the target and the
// actor's current cell; `seen-empty` only cells the actor has seen (in view
// at some step <= t), the target and its current cell excluded.
enum class DistractorRule : uint8_t { kAvoidVisited = 0, kAnyFree = 1, kSeenEmpty = 2 };

// Readings of points the paper leaves open (docs/fidelity.md, "Readings").
// The first value of each is SPEC's and the default.
//
// The input's action planes: a_{t-1}, the action that led to p_t (SPEC §4),
// or a_t, the action taken at p_t ("observed actions-states pairs"); with a_t
// the labels move on by one step too: next action a_{t+1}, next position
// p_{t+2} (p_{t+1} is in the input then), "stay" and p_T past the end.
enum class InputAction : uint8_t { kPrevious = 0, kCurrent = 1 };
// Which steps become samples: every step; only steps with a full input window
// (t >= window, "5 past steps"); or one step per trajectory, drawn from the
// dataset's seed and the trajectory's index (the same for train, eval, bound).
enum class SampleSet : uint8_t { kEvery = 0, kFullWindow = 1, kOnePerTrajectory = 2 };
// "Target visible" in the split of the neglected, viewed and aligned
// conditions: seen at some step <= t (SPEC), or inside the view at t.
enum class VisibleRule : uint8_t { kSeenByT = 0, kInView = 1 };
// The 3 - k distractors of the neglected, viewed and aligned conditions:
// placed by the condition's rule for the rest (SPEC); absent (the sample
// holds the target and k distractors; the other object planes stay empty); or
// on cells the actor has seen empty by t ("at different empty locations").
enum class RestRule : uint8_t { kRandom = 0, kAbsent = 1, kSeenEmpty = 2 };

// The input window of the paper: the last 5 steps.
constexpr int kDefaultWindow = 5;
constexpr int kMaxWindow = 100;  // also never more than the data's step cap

const char* arch_name(Arch a);               // "bel" / "nobel"
Arch parse_arch(const std::string& name);    // throws InputError listing the names
const char* reduction_name(RegReduction r);  // "sum" / "mean" / "layer-mean"
RegReduction parse_reduction(const std::string& name);
const char* distractor_rule_name(DistractorRule r);  // "avoid-visited" / "any-free" / "seen-empty"
DistractorRule parse_distractor_rule(const std::string& name);
const char* input_action_name(InputAction a);  // "previous" / "current"
const char* sample_set_name(SampleSet s);      // "every" / "full-window" / "one-per-trajectory"
const char* visible_rule_name(VisibleRule v);  // "seen-by-t" / "in-view"
const char* rest_rule_name(RestRule r);        // "random" / "absent" / "seen-empty"
// The training settings that are readings (docs/fidelity.md): the keys a
// bound job and [bound] accept beside window, include_final, distractors and
// min_history. Names of settings_table() entries.
const std::vector<std::string>& reading_keys();

// Every setting of one training run. Defaults are the ones chosen by the
// validation sweep in docs/sps.md.
struct TrainSettings {
  Arch arch = Arch::kBel;
  double lr = 0.001;
  uint64_t seed = 1;  // weights, shuffling, distractor draws, validation split
  int batch = 32;
  int max_epochs = 100;
  // Early stopping: epochs without a better validation accuracy before
  // stopping, and never before min_epochs (a noisy early best must not end a
  // run). Patience chosen by replaying the histories of runs made with 15
  // (docs/performance.md, "The paper grid's cost"): 8 keeps the same weights
  // in 10 of 12, no worse on test in the other two, for 25% fewer epochs.
  int patience = 8;
  int min_epochs = 20;
  std::vector<int> milestones = {30, 60, 80, 160};  // MultiStepLR, in epochs
  double gamma = 0.5;
  double l1 = 0.005;  // the paper's values, summed over the weights (preset "paper")
  double l2 = 0.001;
  RegReduction reduction = RegReduction::kSum;
  int min_history = 0;          // keep samples with t >= min_history
  bool include_final = true;    // also the step t = T, the actor on the target
  int window = kDefaultWindow;  // past steps in the input (planes 13..13+window-1)
  bool symmetry = true;         // draw one of the map's 8 symmetries per sample and epoch
  int distractor_draws = 1;  // times each training sample appears per epoch, each with its own draw
  double dropout = 0;        // dropout before the map heads' linear layers in training (0: none)
  bool reg_action_head = true;  // false: the action head's weights carry no L1/L2
  DistractorRule distractors = DistractorRule::kAnyFree;
  InputAction input_action = InputAction::kPrevious;  // readings: see the enums above
  SampleSet sample_set = SampleSet::kEvery;
  VisibleRule visible = VisibleRule::kSeenByT;
  RestRule rest = RestRule::kRandom;
  int validation_maps = 0;            // > 0: this many maps; 0: use the fraction
  double validation_fraction = 0.12;  // of all training maps, rounded, at least 1
  int threads = 1;                    // LibTorch intra-op threads
};

// The readings of `s` and of the data (planner.pad_to) that differ from
// SPEC's, as {"key": value}; empty when every reading is SPEC's.
nlohmann::json reading_values(const TrainSettings& s, int pad_to);

// The trainer's settings table (sim/setting_spec.h): every field of
// TrainSettings, with its range and default, plus "reg_preset". Entries with
// in_campaign set are the keys of a campaign's [training] table; arch, lr and
// seed come from the grid, validation_fraction and threads from the worker.
// to_json, from_json and validate are driven by it. Torch-free (tom_sps_settings).
const std::vector<SettingSpec>& settings_table();

// Throws InputError naming the first bad setting (its range in settings_table()).
void validate(const TrainSettings& s);
// Named L1/L2 presets: "paper" (summed L1 5e-3 + L2 1e-3, the paper's values
// and the default; it drives the action head to a constant, docs/sps.md) and
// "light" (summed 5e-4 + 1e-4, ten times weaker: every head keeps learning).
// Sets l1, l2 and reduction; throws InputError listing the names.
void apply_reg_preset(const std::string& name, TrainSettings* s);
// JSON with every field (enums as names). from_json starts from the defaults,
// accepts a subset of keys and throws InputError naming an unknown or
// ill-typed key, or the new spelling of a renamed one (reg_reduction ->
// reduction, val_maps -> validation_maps). The key "reg_preset" applies apply_reg_preset() and may
// not be combined with l1, l2 or reduction.
void to_json(nlohmann::json& j, const TrainSettings& s);
void from_json(const nlohmann::json& j, TrainSettings& s);
// `stored` (the settings JSON of a checkpoint or a run file) as this build
// writes it: read with from_json, so a key added since it was written takes
// its default, then written again. Settings saved by an earlier build that
// lacked a key compare equal to the same settings now. Throws InputError as
// from_json does. Thread-safe.
nlohmann::json normalized_settings(const nlohmann::json& stored);

// Loss components of one epoch, each the mean over its batches.
struct LossParts {
  double target = 0, action = 0, position = 0, belief = 0, l1 = 0, l2 = 0;
  double total() const { return target + action + position + belief + l1 + l2; }
};

// What on_epoch receives after each epoch (epochs count from 1).
struct EpochReport {
  int epoch = 0;
  int max_epochs = 0;
  double lr = 0;
  LossParts loss;  // weighted terms as they enter the total loss
  double val_target_accuracy = 0;
  double val_action_accuracy = 0;
  double samples_per_s = 0;  // training samples per second of this epoch
  int best_epoch = 0;
  double best_val_target_accuracy = 0;
  int train_samples = 0;
  int val_samples = 0;
};

// What on_progress receives within an epoch (a heartbeat for long epochs).
struct BatchProgress {
  int epoch = 0;              // the epoch being trained, from 1
  int64_t samples_done = 0;   // training rows of this epoch already stepped
  int64_t samples_total = 0;  // training rows per epoch (samples × distractor_draws)
};

// How a caller follows and stops train(). Every member may be empty.
struct TrainHooks {
  // Called after each epoch on the calling thread.
  std::function<void(const EpochReport&)> on_epoch;
  // Checked before every batch: once true, training stops at once, drops the
  // unfinished epoch (the checkpoint keeps the last finished one, so a resumed
  // run is still bit-identical), writes no model and returns the run JSON
  // with "cancelled": true. Not owned; must outlive the call.
  const std::atomic<bool>* cancel = nullptr;
  // Called on the calling thread before the first batch of every epoch and
  // then at most once a second, so a caller can send heartbeats.
  std::function<void(const BatchProgress&)> on_progress;
};

// Sets LibTorch to `threads` intra-op threads and one inter-op thread. The
// inter-op count can be set only once per process, so this does it once
// (std::call_once) and later calls change only the intra-op count.
// Thread-safe.
void configure_threads(int threads);

// Trains one network on `data` (not owned; must outlive the call; datasets
// with has_beliefs() false contribute no belief loss). Writes the final
// (best-validation) model to `model_out` atomically. If `checkpoint_dir` is
// non-empty, a checkpoint is written there after every epoch and a run with
// the same settings and data resumes from it, ending bit-identical to an
// uninterrupted run. `hooks` (TrainHooks) report progress and take a cancel,
// which is also checked before training starts (a cancelled call returns
// {"cancelled": true} and writes nothing).
// Returns the run JSON (its keys: docs/sps.md, "Run JSON"; "resumed_from_epoch"
// is the checkpoint's epoch, 0 for a fresh start). Calls configure_threads(settings.threads). Not
// reentrant with other LibTorch work in the same process that needs other thread counts.
nlohmann::json train(const TrainSettings& settings, const std::vector<const sim::Dataset*>& data,
                     const std::string& model_out, const std::string& checkpoint_dir = {},
                     const TrainHooks& hooks = {});

// Names of every condition evaluate() knows for `test` (global, hidden,
// hidden-history, neglected-, viewed- and aligned-K-seen/unseen for K = 1..3,
// and agent-S for every simulation count S in the data).
std::vector<std::string> all_conditions(const std::vector<const sim::Dataset*>& test);

// Evaluates the model written by train() at `model_path` on `test` (not
// owned). `conditions` empty or {"all"} means all_conditions(test); `phases`
// empty or {"all"} every phase; unknown names throw InputError. Samples
// (min_history, include_final, window) follow the model's settings;
// distractor placement per condition is fixed by `seed` and is the one
// observer_bound() uses. Returns the metrics JSON (its keys: docs/sps.md,
// "Metrics JSON"; "belief_kl" is null for nobel or belief-less data). Samples of `global` (and
// the action, position and belief numbers) come from the trajectories whose simulation count equals
// the training data's, or all trajectories if no such count is present.
// `readings` ({key: value}) replaces the model's test-side readings, visible
// and rest (the others shape the input or the samples, which the model was
// trained on: giving one throws InputError naming it); "readings" in the
// metrics says which were used where not SPEC's.
// The model's bytes must match model_sum_path(model) (train writes it): a
// missing or other checksum throws InputError naming the file, unless
// `unchecked` (eval --unchecked: a model from elsewhere, on the user's word).
// `cancel` (not owned, may be null) is checked before each condition: once
// true, evaluate returns at once with what it has and "cancelled": true (a
// worker told to stop must not spend the seconds a full evaluation takes).
nlohmann::json evaluate(const std::string& model_path, const std::vector<const sim::Dataset*>& test,
                        const std::vector<std::string>& conditions, uint64_t seed, int threads = 1,
                        const std::vector<std::string>& phases = {},
                        const nlohmann::json& readings = nlohmann::json::object(),
                        bool unchecked = false, const std::atomic<bool>* cancel = nullptr);

// The simulation counts of the actors whose trajectories `test` holds
// (null entries skipped), and the same as "20, 40" for messages. Pure; thread-safe.
std::set<uint32_t> simulation_counts(const std::vector<const sim::Dataset*>& test);
std::string counts_text(const std::set<uint32_t>& counts);

// The ideal-observer bound (SPEC §4) on `test` with the samples and
// distractor rule of `settings` (min_history, include_final, window,
// distractors) and the placement evaluate() uses for `seed`: per condition
// and phase the expected accuracy of an observer that picks uniformly among
// the objects its input cannot rule out ("bound": the input window;
// "bound_history": the whole history; "bound_agnostic": the window observer
// not told the phase, which cannot use the current view before the actor
// reacts to it; "ceiling": the same observer of the whole history, which no
// observer of the input beats before or at the sighting; "motion": a real observer of the
// input, told nothing, that follows the actor's approach to an object it has seen and is the
// agnostic window observer otherwise: not a bound but what the input is known to allow, with
// no step counted as known). `train_simulations` picks the base
// trajectories as in evaluate() (0: the first simulation count of the first
// dataset). Returns the bound JSON (its keys: docs/sps.md, "Bound JSON").
// Torch-free work only; thread-safe.
nlohmann::json observer_bound(const std::vector<const sim::Dataset*>& test,
                              const std::vector<std::string>& conditions,
                              const std::vector<std::string>& phases, const TrainSettings& settings,
                              uint64_t seed, uint32_t train_simulations = 0);

// The model file train() writes for a run JSON at `run_json`: the same path
// with ".json" replaced by ".pt" (or ".pt" appended).
std::string model_path_for(const std::string& run_json);

// The checksum file train() writes beside the model at `model`: MODEL.sum,
// one line with the FNV-1a 64 (hex) of the model's bytes. Pure.
std::string model_sum_path(const std::string& model);

}  // namespace tom::sps
