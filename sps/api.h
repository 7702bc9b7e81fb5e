// Public API of the Social Perception System (SPEC §4–5): training and
// evaluation of the observer network. Torch-free on purpose: the trainer
// worker, the CLI and the coordinator include this header without pulling in
// LibTorch. Everything here throws tom::sim::InputError on bad user input
// (the message names the setting or file) and other exceptions on runtime
// failures.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "sim/dataset.h"

namespace tom::sps {

// Which heads the network has: `bel` adds the belief head to `nobel`.
enum class Arch : uint8_t { kBel = 0, kNobel = 1 };
// How the L1/L2 penalties are normalised over the weight tensors:
// sum of all |w|; mean over all weights; or the sum over layers of each
// layer's mean.
enum class RegReduction : uint8_t { kSum = 0, kMean = 1, kLayerMean = 2 };
// Where distractors may go: `avoid-visited` excludes the target and every
// cell the actor stood on up to step t; `any-free` only the target and the
// actor's current cell.
enum class DistractorRule : uint8_t { kAvoidVisited = 0, kAnyFree = 1 };

const char* arch_name(Arch a);               // "bel" / "nobel"
Arch parse_arch(const std::string& name);    // throws InputError listing the names
const char* reduction_name(RegReduction r);  // "sum" / "mean" / "layer-mean"
RegReduction parse_reduction(const std::string& name);
const char* distractor_rule_name(DistractorRule r);  // "avoid-visited" / "any-free"
DistractorRule parse_distractor_rule(const std::string& name);

// Every setting of one training run. Defaults are the ones chosen by the
// validation sweep in docs/sps.md.
struct TrainSettings {
  Arch arch = Arch::kBel;
  double lr = 0.0005;
  uint64_t seed = 1;  // weights, shuffling, distractor draws, validation split
  int batch = 32;
  int max_epochs = 100;
  int patience = 15;    // epochs without a better validation accuracy before stopping
  int min_epochs = 20;  // never stop before this many epochs
  std::vector<int> milestones = {30, 60, 80, 160};  // MultiStepLR, in epochs
  double gamma = 0.5;
  double l1 = 0.0005;
  double l2 = 0.0001;
  RegReduction reduction = RegReduction::kSum;
  int min_history = 0;  // keep samples with t >= min_history
  DistractorRule distractors = DistractorRule::kAvoidVisited;
  int validation_maps = 0;            // > 0: this many maps; 0: use the fraction
  double validation_fraction = 0.12;  // of all training maps, rounded, at least 1
  int threads = 1;                    // LibTorch intra-op threads
};

// Throws InputError naming the first bad setting.
void validate(const TrainSettings& s);
// JSON with every field (enums as names). from_json starts from the defaults,
// accepts a subset of keys and throws InputError naming an unknown or
// ill-typed key.
void to_json(nlohmann::json& j, const TrainSettings& s);
void from_json(const nlohmann::json& j, TrainSettings& s);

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
  int64_t samples_done = 0;   // training samples of this epoch already stepped
  int64_t samples_total = 0;  // training samples per epoch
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
// uninterrupted run. `on_epoch` (may be empty) is called after each epoch on
// the calling thread. `on_progress` (may be empty) is called on the calling
// thread before the first batch of every epoch and then at most once a
// second, so a caller can send heartbeats during long epochs. `cancel` (may be
// null) is checked before every batch: once true, training stops at once,
// drops the unfinished epoch (the checkpoint keeps the last finished one, so a
// resumed run is still bit-identical), does not write the model and returns
// the run JSON with "cancelled": true.
// Returns the run JSON: {"settings", "model", "epochs_run", "best_epoch",
// "best_val_target_accuracy", "train_samples", "val_samples", "val_maps",
// "unplaceable_samples", "train_simulations", "history": [{"epoch", "lr", "loss": {target, action,
// position, belief, l1, l2}, "val_target_accuracy", "val_action_accuracy", "samples_per_s"}],
// "cancelled", "resumed_from_epoch" (the checkpoint's epoch, 0 = a fresh
// start)}. Calls configure_threads(settings.threads). Not reentrant with
// other LibTorch work in the same process that needs other thread counts.
nlohmann::json train(const TrainSettings& settings, const std::vector<const sim::Dataset*>& data,
                     const std::string& model_out, const std::string& checkpoint_dir = {},
                     const std::function<void(const EpochReport&)>& on_epoch = {},
                     const std::atomic<bool>* cancel = nullptr,
                     const std::function<void(const BatchProgress&)>& on_progress = {});

// Names of every condition evaluate() knows for `test` (global, hidden,
// neglected-K-seen/unseen, aligned-K-seen/unseen for K = 1..3, and agent-S
// for every simulation count S in the data).
std::vector<std::string> all_conditions(const std::vector<const sim::Dataset*>& test);

// Evaluates the model written by train() at `model_path` on `test` (not
// owned). `conditions` empty or {"all"} means all_conditions(test); unknown
// names throw InputError. Distractor placement per condition is fixed by
// `seed`. Returns the metrics JSON: {"conditions": {name: {"target_accuracy",
// "samples", "skipped"}}, "next_action_accuracy", "next_position_accuracy",
// "belief_kl" (null for nobel or belief-less data), "model", "seed", "arch",
// "train_simulations"}. Samples of `global` (and the action, position and
// belief numbers) come from the trajectories whose simulation count equals the
// training data's, or all trajectories if no such count is present.
nlohmann::json evaluate(const std::string& model_path, const std::vector<const sim::Dataset*>& test,
                        const std::vector<std::string>& conditions, uint64_t seed, int threads = 1);

// The model file train() writes for a run JSON at `run_json`: the same path
// with ".json" replaced by ".pt" (or ".pt" appended).
std::string model_path_for(const std::string& run_json);

}  // namespace tom::sps
