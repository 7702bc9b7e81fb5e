#include "sim/view.h"

#include <cstdlib>

#include "sim/base/error.h"

namespace tom::sim {

void validate(const ViewSettings& s) {
  if (s.radius < 0)
    throw InputError("view radius must be >= 0 (got " + std::to_string(s.radius) + ")");
}

namespace {
// True if no wall lies strictly between the centres of a and b (Bresenham).
bool line_of_sight(const Map& map, int a, int b) {
  int r0 = map.row(a), c0 = map.col(a);
  const int r1 = map.row(b), c1 = map.col(b);
  const int dr = std::abs(r1 - r0), dc = std::abs(c1 - c0);
  const int sr = r0 < r1 ? 1 : -1, sc = c0 < c1 ? 1 : -1;
  int err = dc - dr;
  while (!(r0 == r1 && c0 == c1)) {
    const int e2 = 2 * err;
    if (e2 > -dr) {
      err -= dr;
      c0 += sc;
    }
    if (e2 < dc) {
      err += dc;
      r0 += sr;
    }
    if ((r0 != r1 || c0 != c1) && map.wall(map.cell(r0, c0))) return false;
  }
  return true;
}
}  // namespace

FieldOfView::FieldOfView(const Map& map, const ViewSettings& s) {
  validate(s);
  const int n = map.cells();
  stride_ = static_cast<size_t>(n);
  cells_.assign(stride_, {});
  mask_.assign(stride_ * stride_, 0);
  for (int from = 0; from < n; ++from) {
    const int r = map.row(from), c = map.col(from);
    for (int rr = std::max(0, r - s.radius); rr <= std::min(map.height() - 1, r + s.radius); ++rr) {
      for (int cc = std::max(0, c - s.radius); cc <= std::min(map.width() - 1, c + s.radius);
           ++cc) {
        const int to = map.cell(rr, cc);
        if (s.occlusion && !line_of_sight(map, from, to)) continue;
        cells_[static_cast<size_t>(from)].push_back(to);
        mask_[static_cast<size_t>(from) * stride_ + static_cast<size_t>(to)] = 1;
      }
    }
  }
}

}  // namespace tom::sim
