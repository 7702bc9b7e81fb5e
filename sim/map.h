// Grid worlds (SPEC §1): walls, free cells, actions and the map generator.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace tom::sim {

// Actions in the SPEC's order. Deterministic; a move into a wall stays put.
enum Action : uint8_t {
  kNorth = 0,
  kEast = 1,
  kSouth = 2,
  kWest = 3,
  kNorthEast = 4,
  kNorthWest = 5,
  kSouthEast = 6,
  kSouthWest = 7,
  kStay = 8,
};
constexpr int kNumActions = 9;

// Row and column offsets of each action (north = row - 1).
constexpr std::array<int, kNumActions> kActionDRow = {-1, 0, 1, 0, -1, -1, 1, 1, 0};
constexpr std::array<int, kNumActions> kActionDCol = {0, 1, 0, -1, 1, -1, 1, -1, 0};

// Returns the action's short name ("N", "E", ..., "stay").
const char* action_name(int action);

// Generator settings with the SPEC's defaults. Validated by validate().
struct MapSettings {
  int width = 11;
  int height = 11;
  int min_segments = 2;  // straight interior wall segments
  int max_segments = 6;
  int min_segment_length = 2;
  int max_segment_length = 5;
  int min_columns = 2;  // single-cell interior walls
  int max_columns = 6;
  double min_free_fraction = 0.5;  // of the interior
};

// Throws InputError naming the first bad field.
void validate(const MapSettings& s);

// An immutable grid. Cell index = row * width + col. Copyable; thread-safe to
// read from many threads.
class Map {
 public:
  Map() = default;
  // Builds a map from its wall mask (size width*height, 1 = wall). Throws
  // InputError if the size does not match or the border is not all walls.
  Map(int width, int height, std::vector<uint8_t> walls);

  int width() const { return width_; }
  int height() const { return height_; }
  int cells() const { return width_ * height_; }
  int row(int cell) const { return cell / width_; }
  int col(int cell) const { return cell % width_; }
  int cell(int row, int col) const { return row * width_ + col; }
  bool wall(int cell) const { return walls_[static_cast<size_t>(cell)] != 0; }
  const std::vector<uint8_t>& walls() const { return walls_; }
  // Free cells in increasing index order.
  const std::vector<int>& free_cells() const { return free_; }

  // Returns the cell reached from `cell` by `action` (the same cell if the
  // destination is a wall). A diagonal move needs only its destination free.
  int step(int cell, int action) const {
    return next_[static_cast<size_t>(cell) * kNumActions + action];
  }
  // True if `action` from `cell` changes the position, or is kStay.
  bool useful(int cell, int action) const { return action == kStay || step(cell, action) != cell; }

  // Shortest-path (8-neighbour) distance between free cells; -1 if unreachable.
  int distance(int from, int to) const { return dist_[static_cast<size_t>(to) * cells() + from]; }
  // Bit mask over actions (bit a set) of the moves from `from` that reduce the
  // distance to `to` by one. Zero when from == to.
  uint16_t toward_mask(int from, int to) const {
    return toward_[static_cast<size_t>(to) * cells() + from];
  }

  // True if every free cell reaches every other.
  bool connected() const;
  // ASCII drawing: '#' wall, '.' free. For tests and logs.
  std::string ascii() const;

 private:
  void precompute();
  int width_ = 0;
  int height_ = 0;
  std::vector<uint8_t> walls_;
  std::vector<int> free_;
  std::vector<int> next_;         // cells * kNumActions
  std::vector<int16_t> dist_;     // [to][from]
  std::vector<uint16_t> toward_;  // [to][from]
};

// Generates map `seed` under `settings` (SPEC §1): border walls, 2–6 wall
// segments and 2–6 columns, resampled until connected and at least half free.
// Same inputs, same map. Thread-safe.
Map generate_map(const MapSettings& settings, uint64_t seed);

}  // namespace tom::sim
