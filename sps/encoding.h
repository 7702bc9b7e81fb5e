// The input encoding (SPEC §4) and the map's symmetries. Torch-free: it
// fills plain float buffers, so it is cheap to test and to compile. Pure
// functions of their arguments; thread-safe.
#pragma once

#include "sim/dataset.h"
#include "sps/api.h"
#include "sps/placement.h"

namespace tom::sps {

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
