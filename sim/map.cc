#include "sim/map.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <sstream>

#include "sim/base/error.h"
#include "sim/base/rng.h"

namespace tom::sim {

const char* action_name(int action) {
  static const char* kNames[kNumActions] = {"N", "E", "S", "W", "NE", "NW", "SE", "SW", "stay"};
  return (action >= 0 && action < kNumActions) ? kNames[action] : "?";
}

namespace {
void require(bool ok, const std::string& what) {
  if (!ok) throw InputError(what);
}

// Attempts of generate_map before it gives up.
constexpr int kMapAttempts = 10000;

// log C(n, k).
double log_choose(int n, int k) {
  return std::lgamma(n + 1.0) - std::lgamma(k + 1.0) - std::lgamma(n - k + 1.0);
}

// log10 of an upper bound of the chance that generate_map(s) finds a map with
// enough free cells in its kMapAttempts attempts (0 or more: no bound). A map
// may have at most `allowed` interior walls; all of them lie in some set S of
// `allowed` cells, so the chance of one attempt is at most the sum over the
// C(interior, allowed) sets S of the chance that every wall drawn lies in S:
// each of the >= min_columns columns (uniform over the interior) with
// probability allowed / interior, each of the >= min_segments segments with
// at most the smaller of two bounds: its first cell in S (a first cell has
// probability at most 1 / ((h - 2)(w - 1 - max_len)) horizontally, 1 / ((h - 1
// - max_len)(w - 2)) vertically), or S holding min_len cells of the segment's
// row (horizontal, h - 2 rows) or column (vertical, w - 2 columns), which at
// most allowed / min_len of them do. Draws are independent given S.
double log10_success_bound(const MapSettings& s, int interior, int allowed) {
  const int w = s.width, h = s.height;
  double lp = log_choose(interior, allowed) + std::log(static_cast<double>(kMapAttempts));
  if (s.min_columns > 0) lp += s.min_columns * std::log(static_cast<double>(allowed) / interior);
  if (s.min_segments > 0) {
    const double start = 0.5 * allowed *
                         (1.0 / ((h - 2.0) * (w - 1.0 - s.max_segment_length)) +
                          1.0 / ((h - 1.0 - s.max_segment_length) * (w - 2.0)));
    const double line = 0.5 * std::floor(static_cast<double>(allowed) / s.min_segment_length) *
                        (1.0 / (h - 2.0) + 1.0 / (w - 2.0));
    const double q = std::min({1.0, start, line});
    lp += s.min_segments * std::log(q);
  }
  return lp / std::log(10.0);
}
}  // namespace

void validate(const MapSettings& s) {
  require(s.width >= 5, "map width must be >= 5 (got " + std::to_string(s.width) + ")");
  require(s.height >= 5, "map height must be >= 5 (got " + std::to_string(s.height) + ")");
  require(s.width <= 64 && s.height <= 64, "map size must be <= 64x64 (got " +
                                               std::to_string(s.width) + "x" +
                                               std::to_string(s.height) + ")");
  require(s.min_segments >= 0 && s.min_segments <= s.max_segments,
          "wall segments: need 0 <= min <= max (got " + std::to_string(s.min_segments) + ".." +
              std::to_string(s.max_segments) + ")");
  require(s.min_segment_length >= 1 && s.min_segment_length <= s.max_segment_length,
          "wall segment length: need 1 <= min <= max (got " + std::to_string(s.min_segment_length) +
              ".." + std::to_string(s.max_segment_length) + ")");
  require(s.max_segment_length <= std::min(s.width, s.height) - 2,
          "wall segment length max " + std::to_string(s.max_segment_length) +
              " does not fit the interior");
  require(s.min_columns >= 0 && s.min_columns <= s.max_columns,
          "columns: need 0 <= min <= max (got " + std::to_string(s.min_columns) + ".." +
              std::to_string(s.max_columns) + ")");
  require(s.min_free_fraction > 0.0 && s.min_free_fraction <= 1.0,
          "min free fraction must be in (0, 1] (got " + std::to_string(s.min_free_fraction) + ")");
  // The fewest walls a map can have (segments and columns may overlap): a
  // floor above what they leave free would fail only after 10,000 maps.
  const int interior = (s.width - 2) * (s.height - 2);
  const int fewest =
      std::max(s.min_segments > 0 ? s.min_segment_length : 0, s.min_columns > 0 ? 1 : 0);
  const int most_free = interior - fewest;
  require(most_free >= 2 && s.min_free_fraction * interior <= most_free,
          "min free fraction " + std::to_string(s.min_free_fraction) + " cannot be met: at least " +
              std::to_string(fewest) + " of the " + std::to_string(interior) +
              " interior cells are walls (min segments and columns), so at most " +
              std::to_string(static_cast<double>(most_free) / interior) + " are free");
  // Walls may overlap, so `fewest` is all a map is sure to have; but many
  // columns and segments drawn at random almost never overlap enough (all 1000
  // on an 11x11 map: no map, every planner attempt failed after 10,000 tries).
  // Refused only when the chance of a map is provably below 1e-12.
  const int need_free = std::max(
      2, static_cast<int>(std::ceil(s.min_free_fraction * interior - 1e-9)));  // rounding: fewer
  const double bound = log10_success_bound(s, interior, interior - need_free);
  require(bound >= -12,
          "min segments and columns cannot be met: " + std::to_string(s.min_segments) +
              " wall segments and " + std::to_string(s.min_columns) + " columns on " +
              std::to_string(interior) + " interior cells leave the " + std::to_string(need_free) +
              " free cells of min free fraction " + std::to_string(s.min_free_fraction) +
              " in fewer than 1 in 10^" +
              std::to_string(static_cast<int>(std::min(999.0, std::floor(-bound)))) + " maps");
}

Map::Map(int width, int height, std::vector<uint8_t> walls)
    : width_(width), height_(height), walls_(std::move(walls)) {
  if (width < 3 || height < 3 || walls_.size() != static_cast<size_t>(width) * height)
    throw InputError("map: wall mask of " + std::to_string(walls_.size()) +
                     " cells does not match " + std::to_string(width) + "x" +
                     std::to_string(height));
  for (int r = 0; r < height; ++r)
    for (int c = 0; c < width; ++c)
      if ((r == 0 || c == 0 || r == height - 1 || c == width - 1) && !wall(cell(r, c)))
        throw InputError("map: border cell (" + std::to_string(r) + "," + std::to_string(c) +
                         ") is not a wall");
  precompute();
}

void Map::precompute() {
  const int n = cells();
  free_.clear();
  for (int i = 0; i < n; ++i)
    if (!wall(i)) free_.push_back(i);
  next_.assign(static_cast<size_t>(n) * kNumActions, 0);
  for (int i = 0; i < n; ++i) {
    for (int a = 0; a < kNumActions; ++a) {
      const int r = row(i) + kActionDRow[a], c = col(i) + kActionDCol[a];
      int dest = i;
      if (r >= 0 && r < height_ && c >= 0 && c < width_ && !wall(cell(r, c))) dest = cell(r, c);
      next_[static_cast<size_t>(i) * kNumActions + a] = wall(i) ? i : dest;
    }
  }
  // All-pairs BFS: moves are symmetric (a diagonal needs only its destination
  // free), so the distance from the target is the distance to it.
  dist_.assign(static_cast<size_t>(n) * n, -1);
  toward_.assign(static_cast<size_t>(n) * n, 0);
  std::vector<int> queue(static_cast<size_t>(n));
  for (int to : free_) {
    int16_t* d = &dist_[static_cast<size_t>(to) * n];
    size_t head = 0, tail = 0;
    d[to] = 0;
    queue[tail++] = to;
    while (head < tail) {
      const int u = queue[head++];
      for (int a = 0; a < kStay; ++a) {
        const int v = step(u, a);
        if (d[v] < 0) {
          d[v] = static_cast<int16_t>(d[u] + 1);
          queue[tail++] = v;
        }
      }
    }
    uint16_t* t = &toward_[static_cast<size_t>(to) * n];
    for (int from : free_) {
      if (from == to || d[from] < 0) continue;
      uint16_t mask = 0;
      for (int a = 0; a < kStay; ++a)
        if (d[step(from, a)] == d[from] - 1) mask = static_cast<uint16_t>(mask | (1u << a));
      t[from] = mask;
    }
  }
}

bool Map::connected() const {
  if (free_.empty()) return false;
  const int16_t* d = &dist_[static_cast<size_t>(free_.front()) * cells()];
  for (int c : free_)
    if (d[c] < 0) return false;
  return true;
}

std::string Map::ascii() const {
  std::ostringstream out;
  for (int r = 0; r < height_; ++r) {
    for (int c = 0; c < width_; ++c) out << (wall(cell(r, c)) ? '#' : '.');
    out << '\n';
  }
  return out.str();
}

Map generate_map(const MapSettings& s, uint64_t seed) {
  validate(s);
  Rng rng(seed);
  const int w = s.width, h = s.height;
  const int interior = (w - 2) * (h - 2);
  // Resampling is almost never needed more than a few times at the defaults;
  // the bound turns an impossible setting into an error instead of a hang.
  for (int attempt = 0; attempt < kMapAttempts; ++attempt) {
    std::vector<uint8_t> walls(static_cast<size_t>(w) * h, 0);
    for (int r = 0; r < h; ++r)
      for (int c = 0; c < w; ++c)
        if (r == 0 || c == 0 || r == h - 1 || c == w - 1) walls[static_cast<size_t>(r) * w + c] = 1;
    const int segments = rng.range(s.min_segments, s.max_segments);
    for (int k = 0; k < segments; ++k) {
      const int len = rng.range(s.min_segment_length, s.max_segment_length);
      const bool horizontal = rng.below(2) == 0;
      const int r0 = horizontal ? rng.range(1, h - 2) : rng.range(1, h - 1 - len);
      const int c0 = horizontal ? rng.range(1, w - 1 - len) : rng.range(1, w - 2);
      for (int i = 0; i < len; ++i) {
        const int r = horizontal ? r0 : r0 + i, c = horizontal ? c0 + i : c0;
        walls[static_cast<size_t>(r) * w + c] = 1;
      }
    }
    const int columns = rng.range(s.min_columns, s.max_columns);
    for (int k = 0; k < columns; ++k) {
      const int r = rng.range(1, h - 2), c = rng.range(1, w - 2);
      walls[static_cast<size_t>(r) * w + c] = 1;
    }
    int free_cells = 0;
    for (uint8_t v : walls) free_cells += v == 0;
    if (free_cells < 2 || free_cells < s.min_free_fraction * interior) continue;
    Map map(w, h, std::move(walls));
    if (map.connected()) return map;
  }
  throw InputError(
      "map generator: no connected map with enough free cells in 10000 attempts; "
      "reduce walls or min_free_fraction");
}

}  // namespace tom::sim
