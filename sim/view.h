// Field of view (SPEC §1): the square of radius r around the actor, clipped at
// the border, optionally with line-of-sight occlusion by walls.
#pragma once

#include <cstdint>
#include <vector>

#include "sim/map.h"

namespace tom::sim {

struct ViewSettings {
  int radius = 2;          // 2 gives the paper's 5x5 view
  bool occlusion = false;  // line of sight blocked by walls
};

// Throws InputError naming the bad field.
void validate(const ViewSettings& s);

// Precomputed view of every cell of one map. Immutable after construction;
// thread-safe to read.
class FieldOfView {
 public:
  FieldOfView(const Map& map, const ViewSettings& settings);

  // Cells visible from `cell`, in increasing index order (includes `cell`).
  const std::vector<int>& visible(int from) const { return cells_[static_cast<size_t>(from)]; }
  // True if `target` is visible from `from`.
  bool sees(int from, int target) const {
    return mask_[static_cast<size_t>(from) * stride_ + static_cast<size_t>(target)] != 0;
  }

 private:
  size_t stride_ = 0;
  std::vector<std::vector<int>> cells_;
  std::vector<uint8_t> mask_;  // [from][target]
};

}  // namespace tom::sim
