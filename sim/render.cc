#include "sim/render.h"

#include <algorithm>
#include <cstdio>
#include <sstream>

#include "sim/base/error.h"

namespace tom::sim {

std::string render_svg(const Map& map, const Trajectory* t, const RenderOptions& opt) {
  const int px = opt.cell_px;
  const int w = map.width() * px, h = map.height() * px;
  int step = 0;
  if (t) {
    step = opt.step < 0 ? t->steps() : opt.step;
    if (step > t->steps())
      throw InputError("render: step " + std::to_string(opt.step) +
                       " is past the trajectory's last step " + std::to_string(t->steps()));
    if (opt.belief && t->beliefs.empty())
      throw InputError("render: this trajectory has no beliefs (another agent's data)");
  }
  std::ostringstream s;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << w << "\" height=\"" << h
    << "\" viewBox=\"0 0 " << w << ' ' << h << "\">\n";
  auto rect = [&](int cell, const char* fill, double opacity = 1.0, int inset = 0) {
    s << "<rect x=\"" << map.col(cell) * px + inset << "\" y=\"" << map.row(cell) * px + inset
      << "\" width=\"" << px - 2 * inset << "\" height=\"" << px - 2 * inset << "\" fill=\"" << fill
      << '"';
    if (opacity < 1.0) s << " fill-opacity=\"" << opacity << '"';
    s << "/>\n";
  };
  for (int c = 0; c < map.cells(); ++c) rect(c, map.wall(c) ? "#000000" : "#ffffff");
  if (t && opt.belief) {
    const float* b = t->belief(step, map.cells());
    const float peak = *std::max_element(b, b + map.cells());
    for (int c = 0; c < map.cells(); ++c)
      if (b[c] > 0.0f && peak > 0.0f) rect(c, "#d62728", 0.15 + 0.7 * b[c] / peak);
  }
  if (t) {
    for (int i = 0; i < step; ++i)
      rect(t->positions[static_cast<size_t>(i)], "#f4a6c8", 1.0, px / 8);
    rect(t->target, "#ffd700", 1.0, px / 8);
  }
  for (int c : opt.distractors) {
    if (c < 0 || c >= map.cells() || map.wall(c))
      throw InputError("render: distractor cell " + std::to_string(c) + " is not a free cell");
    rect(c, "#2ca02c", 1.0, px / 8);
  }
  if (t) {
    const int cur = t->positions[static_cast<size_t>(step)];
    s << "<circle cx=\"" << map.col(cur) * px + px / 2 << "\" cy=\"" << map.row(cur) * px + px / 2
      << "\" r=\"" << px * 3 / 8 << "\" fill=\"#1f4fd8\"/>\n";
  }
  // Thin grid lines so cells can be counted.
  for (int r = 0; r <= map.height(); ++r)
    s << "<line x1=\"0\" y1=\"" << r * px << "\" x2=\"" << w << "\" y2=\"" << r * px
      << "\" stroke=\"#999\" stroke-width=\"1\"/>\n";
  for (int c = 0; c <= map.width(); ++c)
    s << "<line x1=\"" << c * px << "\" y1=\"0\" x2=\"" << c * px << "\" y2=\"" << h
      << "\" stroke=\"#999\" stroke-width=\"1\"/>\n";
  s << "</svg>\n";
  return s.str();
}

}  // namespace tom::sim
