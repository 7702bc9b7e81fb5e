// Samples, distractor placement, test conditions and the 20-plane input
// encoding (SPEC §4). Torch-free: it fills plain float buffers, so it is cheap
// to test and to compile. Everything is a pure function of its arguments (the
// randomness comes from an explicit Rng); thread-safe.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "sim/dataset.h"
#include "sim/rng.h"
#include "sim/view.h"
#include "sps/api.h"

namespace tom::sps {

constexpr int kObjects = 4;  // the target and three distractors
constexpr int kDistractors = kObjects - 1;
constexpr int kHistory = 5;      // past positions in the input window
constexpr int kPlanes = 20;      // SPEC §4 plane count
constexpr int kActionPlane = 0;  // 0..8: previous action, one-hot, tiled
constexpr int kObjectPlane = 9;  // 9..12: objects in random order
constexpr int kPastPlane = 13;   // 13..17: position 1..5 steps ago
constexpr int kWallPlane = 18;
constexpr int kCurrentPlane = 19;

// One sample: step t of trajectory `traj` of dataset `dataset`.
struct SampleRef {
  int32_t dataset = 0;
  int32_t traj = 0;
  int32_t t = 0;
};

// Object cells in plane order (plane kObjectPlane + i holds cells[i]).
struct Objects {
  std::array<int, kObjects> cells{};
};

// Appends one sample per step t = min_history..T-1 of every trajectory of `d`
// whose simulation count is `simulations` (0 = any).
void append_samples(const sim::Dataset& d, int dataset_index, int min_history, uint32_t simulations,
                    std::vector<SampleRef>* out);

// What the actor had done and seen by step t of a trajectory.
struct StepContext {
  std::vector<uint8_t> visited;        // cells stood on at steps 0..t
  std::vector<uint8_t> viewed;         // cells in view at steps 0..t
  std::vector<uint8_t> window_viewed;  // cells in view at steps max(0,t-kHistory)..t
  std::vector<uint8_t> future;         // cells of p_{t+1..T}
};
StepContext step_context(const sim::Map& map, const sim::FieldOfView& view,
                         const sim::Trajectory& tr, int t);

// A test condition (SPEC §4).
struct Condition {
  enum Kind : uint8_t { kGlobal, kHidden, kNeglected, kAligned, kAgent } kind = kGlobal;
  int k = 0;                 // neglected/aligned: distractors in the special cells
  bool seen = false;         // neglected/aligned: samples whose target was seen by t
  uint32_t simulations = 0;  // agent: the trajectories' simulation count
  std::string name;
};
// Parses "global", "hidden", "neglected-K-seen", "aligned-K-unseen",
// "agent-S", ...; throws InputError on anything else.
Condition parse_condition(const std::string& name);

// True if the sample belongs to the condition's population (before placement):
// hidden and the *-unseen conditions need seen[t] == 0, the *-seen ones 1.
bool in_population(const Condition& c, const sim::Trajectory& tr, int t);

// Draws the three distractors for step t under condition `c` (global and
// agent use the plain rule) and shuffles the four objects into plane order.
// Returns false (and leaves `out` unspecified) if the cells the condition
// needs are not available, e.g. no future path cells left.
bool place_objects(const Condition& c, DistractorRule rule, const sim::Map& map,
                   const sim::Trajectory& tr, int t, const StepContext& ctx, sim::Rng& rng,
                   Objects* out);

// Writes the kPlanes x cells input of step t into `out` (kPlanes * map.cells()
// floats, plane-major), objects from `objects`.
void encode(const sim::Map& map, const sim::Trajectory& tr, int t, const Objects& objects,
            float* out);

}  // namespace tom::sps
