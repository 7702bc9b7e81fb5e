// SVG drawings of a map and a trajectory in the paper's colour code.
#pragma once

#include <string>
#include <vector>

#include "sim/episode.h"
#include "sim/map.h"

namespace tom::sim {

struct RenderOptions {
  int step = -1;                 // the "current" step t; -1 = the last step
  bool belief = false;           // overlay the actor's belief b_t as a heat map
  std::vector<int> distractors;  // cells drawn as green distractors
  int cell_px = 40;
};

// Returns an SVG document: black walls, white free cells, yellow target, green
// distractors, blue current position, pink past positions, and optionally the
// belief as a red heat map. `trajectory` may be null (map only). Throws
// InputError if the step is out of range or the belief is requested for a
// trajectory without beliefs.
std::string render_svg(const Map& map, const Trajectory* trajectory, const RenderOptions& opt);

}  // namespace tom::sim
