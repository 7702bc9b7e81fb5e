// Where the objects go and what an observer can tell from them: the step
// context, the test conditions (SPEC §4), distractor placement under a
// condition and the distractor rule, and the ideal, agnostic and motion
// observers over the placed samples. Torch-free, shared by the trainer,
// evaluation and the ideal-observer bound so that all three see the same
// samples with the same objects. Everything is a pure function of its
// arguments (the randomness comes from an explicit Rng); thread-safe.
// Private to sps/.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "sim/base/rng.h"
#include "sim/dataset.h"
#include "sim/view.h"
#include "sps/api.h"
#include "sps/samples.h"

namespace tom::sps {

constexpr int kObjects = 4;  // the target and three distractors
constexpr int kDistractors = kObjects - 1;

// Object cells in plane order (plane kObjectPlane + i holds cells[i]); a
// cell of kAbsent leaves its plane empty (RestRule::kAbsent).
constexpr int kAbsent = -1;
struct Objects {
  std::array<int, kObjects> cells{};
};

// What the actor had done and seen by step t of a trajectory. "Window" is
// the steps the input shows: t-W..t-1 in the past planes plus t itself.
struct StepContext {
  std::vector<uint8_t> visited;               // cells stood on at steps 0..t
  std::vector<uint8_t> viewed;                // cells in view at steps 0..t
  std::vector<uint8_t> viewed_before;         // cells in view at steps 0..t-1
  std::vector<uint8_t> window_viewed;         // cells in view at steps max(0,t-W)..t
  std::vector<uint8_t> window_viewed_before;  // cells in view at steps max(0,t-W)..t-1
  std::vector<uint8_t> window_stood;          // cells stood on at t-W..t-1, not p_t
  std::vector<uint8_t> current_view;          // cells in view at step t
  std::vector<uint8_t> future;                // cells of p_{t+1..T}
};
StepContext step_context(const sim::Map& map, const sim::FieldOfView& view,
                         const sim::Trajectory& tr, int t, int window);

// A test condition (SPEC §4).
struct Condition {
  enum Kind : uint8_t {
    kGlobal,
    kHidden,         // unseen; the 3 distractors in cells viewed within the window
    kHiddenHistory,  // unseen; the 3 distractors in cells ever viewed (first release)
    kNeglected,      // k distractors on cells stood on in the window, the rest at random
    kViewed,         // k in cells viewed in the window, the rest never viewed (first release)
    kAligned,        // k on the actor's future path, the rest at random
    kAgent
  } kind = kGlobal;
  int k = 0;                 // neglected/viewed/aligned: distractors in the special cells
  bool seen = false;         // neglected/viewed/aligned: samples whose target was seen by t
  uint32_t simulations = 0;  // agent: the trajectories' simulation count
  std::string name;
};
// Parses "global", "hidden", "hidden-history", "neglected-K-seen",
// "viewed-K-unseen", "aligned-K-seen", "agent-S", ...; throws InputError on
// anything else.
Condition parse_condition(const std::string& name);

// True if the sample belongs to the condition's population (before placement):
// hidden needs the target unseen at t, *-unseen likewise, *-seen seen ("seen"
// as `visible` reads it: seen by t, or in `view` at t).
bool in_population(const Condition& c, const sim::Trajectory& tr, int t,
                   VisibleRule visible = VisibleRule::kSeenByT,
                   const sim::FieldOfView* view = nullptr);

// Draws the three distractors for step t under condition `c` (global and
// agent use the plain rule; a condition's special cells override the rule's
// exclusions) and shuffles the four objects into plane order. With
// RestRule::kAbsent the neglected, viewed and aligned conditions place their
// k distractors only. Returns false (and leaves `out` unspecified) if the
// cells the condition needs are not available, e.g. no future path cells left.
bool place_objects(const Condition& c, DistractorRule rule, const sim::Map& map,
                   const sim::Trajectory& tr, int t, const StepContext& ctx, sim::Rng& rng,
                   Objects* out, RestRule rest = RestRule::kRandom);

// Samples with their objects placed under one condition.
struct PlacedSet {
  std::vector<SampleRef> refs;
  std::vector<Objects> objects;
  std::vector<Phase> phases;
  std::vector<float> bound;           // the ideal window observer's expected accuracy
  std::vector<float> bound_history;   // the same for an observer of the whole history
  std::vector<float> bound_agnostic;  // the window observer that is not told the phase
  std::vector<float> ceiling;         // the history observer not told the phase: no input beats it
  std::vector<float> motion;          // the motion observer: what an observer of the input reaches
  int skipped = 0;                    // in the population but not placeable
};

// Places objects under `cond` for every sample of `refs` in its population,
// sample i with the RNG seeded derive_seed(seed, i), by the distractor rule,
// window and readings of `s`; computes the observers when `with_bounds`.
PlacedSet place_all(const Corpus& c, const std::vector<SampleRef>& refs, const Condition& cond,
                    const TrainSettings& s, uint64_t seed, bool with_bounds);

// The seed of condition `name`'s placement under the evaluation seed.
uint64_t condition_seed(uint64_t seed, const std::string& name);

// Expected accuracy of picking uniformly among the objects `possible(cell)`
// admits: 1/|candidates| if the target is one of them, a uniform guess over
// all objects if none is. Thread-safe.
template <typename Possible>
double uniform_among(const Objects& objects, int target, Possible possible) {
  int candidates = 0;
  bool target_in = false;
  for (int cell : objects.cells) {
    if (cell == kAbsent || !possible(static_cast<size_t>(cell))) continue;
    ++candidates;
    target_in = target_in || cell == target;
  }
  if (candidates == 0) {
    int present = 0;
    for (int cell : objects.cells) present += cell != kAbsent;
    return 1.0 / present;
  }
  return target_in ? 1.0 / candidates : 0.0;
}

// The ideal observer's expected accuracy on one placed sample: uniform among
// the objects the input cannot rule out. Unseen: the target is in no cell
// viewed in the window (or, with `history`, ever); sighting: it is in the
// current view and in no cell viewed before within the window (or ever);
// later and final: known (1). With detection < 1 this is the accuracy of
// that exclusion rule, not the Bayes optimum.
double ideal_observer(Phase phase, const Objects& objects, int target, const StepContext& ctx,
                      bool history);
// The same window observer when it is not told whether the target came into
// view at t (the actor has not reacted to it yet, so the input cannot show
// it): before and at the sighting it can only rule out objects viewed at
// t-W..t-1, uniformly among the rest (the exact Bayes optimum for that
// input); later and final count as known (1). With `history` it rules out
// objects viewed at 0..t-1: no observer of the input can do better before
// or at the sighting (the input is part of the history and the phase cannot
// be read from it), so this is the ceiling.
double agnostic_observer(Phase phase, const Objects& objects, int target, const StepContext& ctx,
                         bool history = false);
// The observers of an input that holds a_t (InputAction::kCurrent). The actor
// reacts to what it sees with a_t, so the input may tell the phase; granting
// that generously, before the sighting the observer rules out every object
// viewed at 0..t (or t-W..t with `history` false), at the sighting it picks
// among the objects newly in view that a_t brings one step closer (all newly
// viewed ones if the target is not among them), later and final count as
// known. With `history` it is the ceiling of that input. Thread-safe.
double action_observer(Phase phase, const Objects& objects, int target, const StepContext& ctx,
                       const sim::Map& map, const sim::Trajectory& tr, int t, bool history);
// The phase-agnostic observers when distractors go only on cells seen by t
// (DistractorRule::kSeenEmpty): an object on a cell never in view up to t
// can only be the target, so it picks among those if any, else among the
// objects newly in view at t; later and final count as known. With `history`
// it knows every cell viewed (the Bayes optimum for that input); without, the
// window's cells only (an approximation). Thread-safe.
double seen_empty_observer(Phase phase, const Objects& objects, int target, const StepContext& ctx,
                           bool history);
// A real observer of the input, told nothing: it picks uniformly among the
// objects viewed within the window before t that every move since the object
// first came into view (within the window) has brought one step closer on the
// map (the actor walks a shortest path to a target it has seen), if any
// object passes; otherwise it is the agnostic window observer. Unlike the
// four above it does not count the later and final steps as known, so a
// network can reach it: a floor of what the input allows, not a bound
// (docs/fidelity.md, "After the sighting"). `ctx` is step_context(map, view,
// tr, t, window). Thread-safe.
double motion_observer(const Objects& objects, int target, const StepContext& ctx,
                       const sim::Map& map, const sim::FieldOfView& view, const sim::Trajectory& tr,
                       int t, int window);
// The rule of motion_observer for one cell: viewed within the window before t,
// and every move since it first came into view there brought the actor one
// step closer. Thread-safe.
bool approached_since_seen(size_t cell, const StepContext& ctx, const sim::Map& map,
                           const sim::FieldOfView& view, const sim::Trajectory& tr, int t,
                           int window);

// Parses condition names ("all" or empty = every one the test data allows).
std::vector<Condition> parse_conditions(const std::vector<std::string>& names,
                                        const std::vector<const sim::Dataset*>& test);

// The JSON entry of one condition: {"samples", "skipped", "bound",
// "bound_history", "bound_agnostic", "ceiling", "motion", "target_accuracy" (only with
// `correct`, one flag per sample of `s`), "phases": {name: {"samples", "bound",
// "bound_history", "bound_agnostic", "ceiling", "motion", "target_accuracy"}} for each of
// `phases`}. Means are null without samples.
nlohmann::json condition_entry(const PlacedSet& s, const std::vector<uint8_t>* correct,
                               const std::vector<Phase>& phases);

}  // namespace tom::sps
