#include "sps/encoding.h"

#include <algorithm>
#include <cstring>

namespace tom::sps {

void encode(const sim::Map& map, const sim::Trajectory& tr, int t, const Objects& objects,
            int window, float* out, InputAction input) {
  const int n = map.cells();
  std::memset(out, 0,
              sizeof(float) * static_cast<size_t>(planes_for(window)) * static_cast<size_t>(n));
  auto plane = [&](int p) { return out + static_cast<size_t>(p) * static_cast<size_t>(n); };
  if (const int act = input_action_at(tr, t, input); act >= 0) {
    float* a = plane(kActionPlane + act);
    std::fill(a, a + n, 1.0f);
  }
  for (int i = 0; i < kObjects; ++i)
    if (objects.cells[static_cast<size_t>(i)] != kAbsent)
      plane(kObjectPlane + i)[objects.cells[static_cast<size_t>(i)]] = 1.0f;
  for (int k = 1; k <= window && t - k >= 0; ++k) {
    plane(kPastPlane + k - 1)[tr.positions[static_cast<size_t>(t - k)]] = 1.0f;
  }
  float* w = plane(wall_plane(window));
  for (int c = 0; c < n; ++c) w[c] = map.wall(c) ? 1.0f : 0.0f;
  plane(current_plane(window))[tr.positions[static_cast<size_t>(t)]] = 1.0f;
}

int symmetry_count(int height, int width) {
  return height == width ? 8 : 4;
}

namespace {
// Symmetry `sym` on a displacement (dr, dc): 0 identity, 1 half turn, 2 flip
// rows, 3 flip columns (the four of any rectangle), then for squares 4
// transpose, 5 anti-transpose, 6 and 7 the quarter turns.
void transform_vector(int sym, int dr, int dc, int* odr, int* odc) {
  switch (sym) {
    case 1:
      *odr = -dr;
      *odc = -dc;
      return;
    case 2:
      *odr = -dr;
      *odc = dc;
      return;
    case 3:
      *odr = dr;
      *odc = -dc;
      return;
    case 4:
      *odr = dc;
      *odc = dr;
      return;
    case 5:
      *odr = -dc;
      *odc = -dr;
      return;
    case 6:
      *odr = dc;
      *odc = -dr;
      return;
    case 7:
      *odr = -dc;
      *odc = dr;
      return;
    default:
      *odr = dr;
      *odc = dc;
      return;
  }
}
}  // namespace

int transform_cell(int sym, int height, int width, int cell) {
  const int r = cell / width, c = cell % width;
  // Work on doubled coordinates about the centre so every symmetry is linear.
  int dr = 2 * r - (height - 1), dc = 2 * c - (width - 1), odr = 0, odc = 0;
  transform_vector(sym, dr, dc, &odr, &odc);
  const int nr = (odr + (height - 1)) / 2, nc = (odc + (width - 1)) / 2;
  return nr * width + nc;
}

int transform_action(int sym, int action) {
  int odr = 0, odc = 0;
  transform_vector(sym, sim::kActionDRow[static_cast<size_t>(action)],
                   sim::kActionDCol[static_cast<size_t>(action)], &odr, &odc);
  for (int a = 0; a < sim::kNumActions; ++a) {
    if (sim::kActionDRow[static_cast<size_t>(a)] == odr &&
        sim::kActionDCol[static_cast<size_t>(a)] == odc)
      return a;
  }
  return action;
}

void transform_cells(int sym, int height, int width, float* v, float* scratch) {
  if (sym == 0) return;
  const int n = height * width;
  std::copy(v, v + n, scratch);
  for (int c = 0; c < n; ++c) v[transform_cell(sym, height, width, c)] = scratch[c];
}

void transform_input(int sym, int height, int width, int planes, float* x, float* scratch) {
  if (sym == 0) return;
  const size_t n = static_cast<size_t>(height) * static_cast<size_t>(width);
  std::copy(x, x + n * static_cast<size_t>(planes), scratch);
  for (int a = 0; a < sim::kNumActions; ++a) {
    const float* from = scratch + static_cast<size_t>(kActionPlane + a) * n;
    std::copy(from, from + n, x + static_cast<size_t>(kActionPlane + transform_action(sym, a)) * n);
  }
  std::vector<int> to(n);
  for (size_t c = 0; c < n; ++c) to[c] = transform_cell(sym, height, width, static_cast<int>(c));
  for (int p = kObjectPlane; p < planes; ++p) {
    const float* from = scratch + static_cast<size_t>(p) * n;
    float* dst = x + static_cast<size_t>(p) * n;
    for (size_t c = 0; c < n; ++c) dst[to[c]] = from[c];
  }
}

}  // namespace tom::sps
