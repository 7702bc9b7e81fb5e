// Samples, phases, distractor placement, test conditions, the input encoding
// and the map's symmetries (SPEC §4). Torch-free: it fills plain float
// buffers, so it is cheap to test and to compile. Everything is a pure
// function of its arguments (the randomness comes from an explicit Rng);
// thread-safe.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "sim/base/rng.h"
#include "sim/dataset.h"
#include "sim/view.h"
#include "sps/api.h"

namespace tom::sps {

constexpr int kObjects = 4;  // the target and three distractors
constexpr int kDistractors = kObjects - 1;
constexpr int kActionPlane = 0;  // 0..8: previous action, one-hot, tiled
constexpr int kObjectPlane = 9;  // 9..12: objects in random order
constexpr int kPastPlane = 13;   // 13..13+W-1: position 1..W steps ago
// Planes of the input for an input window of `window` past steps: 20 for the
// paper's 5 (actions 9, objects 4, past W, walls, current position).
constexpr int planes_for(int window) {
  return kPastPlane + window + 2;
}
constexpr int wall_plane(int window) {
  return kPastPlane + window;
}
constexpr int current_plane(int window) {
  return kPastPlane + window + 1;
}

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

// Writes the planes_for(window) x cells input of step t into `out`
// (plane-major), objects from `objects`, the action planes as `input` reads.
void encode(const sim::Map& map, const sim::Trajectory& tr, int t, const Objects& objects,
            int window, float* out, InputAction input = InputAction::kPrevious);

// The map's symmetries: 8 (rotations and reflections) for a square map, 4
// (identity, both flips, half turn) otherwise. Symmetry 0 is the identity.
// The simulator is invariant under each (square view, moves that need only
// their destination free), so a transformed trajectory is one the same actor
// could have produced on the transformed map.
int symmetry_count(int height, int width);
int transform_cell(int sym, int height, int width, int cell);
int transform_action(int sym, int action);
// Applies symmetry `sym` in place to one encoded input (planes x cells):
// spatial planes are permuted cell by cell, the action planes by action.
// `scratch` holds at least planes * height * width floats.
void transform_input(int sym, int height, int width, int planes, float* x, float* scratch);
// Applies it to a per-cell vector (a belief), `scratch` of height * width.
void transform_cells(int sym, int height, int width, float* v, float* scratch);

}  // namespace tom::sps
