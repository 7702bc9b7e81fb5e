// Hand-made datasets for the SPS tests: small bordered maps and random walks
// with consistent seen flags and beliefs, built in memory (no files, no
// planner), so each test controls exactly what the network sees.
#pragma once

#include <algorithm>
#include <vector>

#include "sim/base/rng.h"
#include "sim/dataset.h"
#include "sim/view.h"

namespace tom::sps::testing {

// A width x height map with border walls and the interior cells in `inner`
// turned into walls.
inline sim::Map bordered_map(int width, int height, const std::vector<int>& inner = {}) {
  std::vector<uint8_t> walls(static_cast<size_t>(width * height), 0);
  for (int r = 0; r < height; ++r) {
    for (int c = 0; c < width; ++c) {
      if (r == 0 || c == 0 || r == height - 1 || c == width - 1)
        walls[static_cast<size_t>(r * width + c)] = 1;
    }
  }
  for (int cell : inner) walls[static_cast<size_t>(cell)] = 1;
  return sim::Map(width, height, walls);
}

// Fills seen flags and beliefs (uniform over free cells never in view, or a
// point mass once the target was seen) for a trajectory whose positions,
// actions and target are set.
inline void fill_observations(const sim::Map& map, const sim::FieldOfView& view,
                              sim::Trajectory& tr, bool beliefs) {
  const int cells = map.cells();
  std::vector<uint8_t> viewed(static_cast<size_t>(cells), 0);
  bool seen = false;
  tr.seen.clear();
  tr.beliefs.clear();
  for (size_t t = 0; t < tr.positions.size(); ++t) {
    for (int v : view.visible(tr.positions[t])) viewed[static_cast<size_t>(v)] = 1;
    seen = seen || viewed[static_cast<size_t>(tr.target)];
    tr.seen.push_back(seen ? 1 : 0);
    if (!beliefs) continue;
    std::vector<float> b(static_cast<size_t>(cells), 0.0f);
    if (seen) {
      b[static_cast<size_t>(tr.target)] = 1.0f;
    } else {
      int n = 0;
      for (int c : map.free_cells()) n += viewed[static_cast<size_t>(c)] ? 0 : 1;
      for (int c : map.free_cells()) {
        if (!viewed[static_cast<size_t>(c)])
          b[static_cast<size_t>(c)] = 1.0f / static_cast<float>(n);
      }
    }
    tr.beliefs.insert(tr.beliefs.end(), b.begin(), b.end());
  }
  if (tr.seen.size() > tr.actions.size()) tr.seen.resize(tr.actions.size() + 1);
}

// 7x7 map, interior wall at (3,3). The actor walks (1,1) E (1,2) E (1,3)
// S (2,3) S (blocked: stays) SE (3,4) SE (4,5) S (5,5), the target: T = 7.
struct Walk {
  sim::Map map = bordered_map(7, 7, {3 * 7 + 3});
  sim::FieldOfView view{map, sim::ViewSettings{}};
  sim::Trajectory tr;
  Walk() {
    tr.target = map.cell(5, 5);
    tr.simulations = 250;
    tr.positions = {static_cast<int16_t>(map.cell(1, 1))};
    for (int a : {sim::kEast, sim::kEast, sim::kSouth, sim::kSouth, sim::kSouthEast,
                  sim::kSouthEast, sim::kSouth}) {
      tr.actions.push_back(static_cast<uint8_t>(a));
      tr.positions.push_back(static_cast<int16_t>(map.step(tr.positions.back(), a)));
    }
    fill_observations(map, view, tr, true);
    tr.reached = true;
  }
  // The same walk on a fixed horizon of `length` steps (planner.pad_to).
  sim::Trajectory padded(int length) const {
    sim::Trajectory p = tr;
    while (p.steps() < length) {
      p.actions.push_back(static_cast<uint8_t>(sim::kStay));
      p.positions.push_back(p.positions.back());
    }
    fill_observations(map, view, p, true);
    return p;
  }
  float at(const std::vector<float>& x, int plane, int cell) const {
    return x[static_cast<size_t>(plane * map.cells() + cell)];
  }
  float plane_sum(const std::vector<float>& x, int plane) const {
    float s = 0;
    for (int c = 0; c < map.cells(); ++c) s += at(x, plane, c);
    return s;
  }
};

// A trajectory that walks greedily toward the target (random among the best
// moves), up to `cap` steps.
inline sim::Trajectory walk(const sim::Map& map, const sim::FieldOfView& view, uint32_t map_index,
                            int start, int target, int cap, bool beliefs, sim::Rng& rng,
                            uint32_t simulations = 250) {
  sim::Trajectory tr;
  tr.map = map_index;
  tr.simulations = simulations;
  tr.target = target;
  tr.positions.push_back(static_cast<int16_t>(start));
  int p = start;
  while (p != target && tr.steps() < cap) {
    const uint16_t mask = map.toward_mask(p, target);
    std::vector<int> moves;
    for (int a = 0; a < sim::kNumActions; ++a) {
      if (mask & (1u << a)) moves.push_back(a);
    }
    // A random detour one time in four keeps the actions varied.
    int a = moves.empty() || rng.below(4) == 0
                ? static_cast<int>(rng.below(sim::kNumActions))
                : moves[rng.below(static_cast<uint32_t>(moves.size()))];
    p = map.step(p, a);
    tr.actions.push_back(static_cast<uint8_t>(a));
    tr.positions.push_back(static_cast<int16_t>(p));
  }
  tr.reached = p == target;
  fill_observations(map, view, tr, beliefs);
  return tr;
}

// `maps` small maps (7x7 with one interior column each) with `per_map`
// greedy walks each. own = false makes it another agent's data (no beliefs).
inline sim::Dataset make_dataset(int maps, int per_map, uint64_t seed, bool own = true,
                                 int size = 7, uint32_t simulations = 250) {
  sim::Dataset d;
  d.settings.maps = maps;
  d.settings.trajectories = per_map;
  d.settings.seed = seed;
  d.settings.own = own;
  d.settings.map.width = size;
  d.settings.map.height = size;
  d.settings.simulations = {static_cast<int>(simulations)};
  sim::Rng rng(seed);
  for (int m = 0; m < maps; ++m) {
    const int inner = size + 2 + static_cast<int>(rng.below(static_cast<uint32_t>(size - 4)));
    d.maps.push_back(bordered_map(size, size, {inner}));
  }
  for (int m = 0; m < maps; ++m) {
    const sim::Map& map = d.maps[static_cast<size_t>(m)];
    const sim::FieldOfView view(map, d.settings.view);
    const std::vector<int>& free = map.free_cells();
    for (int j = 0; j < per_map; ++j) {
      const int start = free[rng.below(static_cast<uint32_t>(free.size()))];
      int target = start;
      while (target == start) target = free[rng.below(static_cast<uint32_t>(free.size()))];
      d.trajectories.push_back(
          walk(map, view, static_cast<uint32_t>(m), start, target, 12, own, rng, simulations));
    }
  }
  return d;
}

}  // namespace tom::sps::testing
