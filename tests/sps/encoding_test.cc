// The 20-plane encoding and the map's symmetries (SPEC §4).
#include "sps/encoding.h"

#include <gtest/gtest.h>

#include <set>

#include "sim/base/error.h"
#include "tests/sps/fixture.h"

namespace tom::sps {
namespace {

using testing::bordered_map;
using testing::fill_observations;
using testing::Walk;

TEST(Encoding, WalkFixtureGoesWhereTheTestsExpect) {
  Walk w;
  ASSERT_EQ(w.tr.positions.back(), w.map.cell(5, 5));
  EXPECT_EQ(w.tr.positions[3], w.map.cell(2, 3));
  EXPECT_EQ(w.tr.positions[4], w.map.cell(2, 3));  // south into the wall at (3,3): stays
}

TEST(Encoding, PinsEveryPlaneAtAMidTrajectoryStep) {
  Walk w;
  const int t = 3;  // at (2,3), arrived by a south move from (1,3)
  Objects o;
  o.cells = {w.map.cell(4, 1), w.tr.target, w.map.cell(5, 1), w.map.cell(1, 5)};
  std::vector<float> x(static_cast<size_t>(planes_for(kDefaultWindow) * w.map.cells()), -1.0f);
  encode(w.map, w.tr, t, o, kDefaultWindow, x.data());
  const int n = w.map.cells();
  // 0..8: the previous action (south = 2) tiled over the grid.
  for (int a = 0; a < sim::kNumActions; ++a) {
    EXPECT_EQ(w.plane_sum(x, kActionPlane + a), a == sim::kSouth ? static_cast<float>(n) : 0.0f)
        << "action " << a;
  }
  // 9..12: one object per plane, in the given order.
  for (int i = 0; i < kObjects; ++i) {
    EXPECT_EQ(w.plane_sum(x, kObjectPlane + i), 1.0f);
    EXPECT_EQ(w.at(x, kObjectPlane + i, o.cells[static_cast<size_t>(i)]), 1.0f);
  }
  // 13..17: positions 1, 2, 3 steps ago; 4 and 5 steps ago precede the start.
  EXPECT_EQ(w.at(x, kPastPlane + 0, w.map.cell(1, 3)), 1.0f);
  EXPECT_EQ(w.at(x, kPastPlane + 1, w.map.cell(1, 2)), 1.0f);
  EXPECT_EQ(w.at(x, kPastPlane + 2, w.map.cell(1, 1)), 1.0f);
  for (int k = 0; k < 3; ++k) EXPECT_EQ(w.plane_sum(x, kPastPlane + k), 1.0f);
  EXPECT_EQ(w.plane_sum(x, kPastPlane + 3), 0.0f);
  EXPECT_EQ(w.plane_sum(x, kPastPlane + 4), 0.0f);
  // 18: walls; 19: the current position.
  for (int c = 0; c < n; ++c)
    EXPECT_EQ(w.at(x, wall_plane(kDefaultWindow), c), w.map.wall(c) ? 1.0f : 0.0f);
  EXPECT_EQ(w.plane_sum(x, current_plane(kDefaultWindow)), 1.0f);
  EXPECT_EQ(w.at(x, current_plane(kDefaultWindow), w.map.cell(2, 3)), 1.0f);
}

TEST(Encoding, FirstStepHasNoActionAndNoPast) {
  Walk w;
  Objects o;
  o.cells = {w.tr.target, w.map.cell(4, 1), w.map.cell(5, 1), w.map.cell(1, 5)};
  std::vector<float> x(static_cast<size_t>(planes_for(kDefaultWindow) * w.map.cells()), -1.0f);
  encode(w.map, w.tr, 0, o, kDefaultWindow, x.data());
  for (int p = kActionPlane; p < kObjectPlane; ++p) EXPECT_EQ(w.plane_sum(x, p), 0.0f);
  for (int p = kPastPlane; p < wall_plane(kDefaultWindow); ++p) EXPECT_EQ(w.plane_sum(x, p), 0.0f);
  EXPECT_EQ(w.at(x, current_plane(kDefaultWindow), w.map.cell(1, 1)), 1.0f);
}

TEST(Encoding, LateStepFillsAllFivePastPlanesAndDropsTheSixth) {
  Walk w;
  const int t = 6;  // p6 = (4,5); p5..p1 are the five past positions, p0 is out of the window
  Objects o;
  o.cells = {w.tr.target, w.map.cell(4, 1), w.map.cell(5, 1), w.map.cell(1, 5)};
  std::vector<float> x(static_cast<size_t>(planes_for(kDefaultWindow) * w.map.cells()), 0.0f);
  encode(w.map, w.tr, t, o, kDefaultWindow, x.data());
  for (int k = 1; k <= kDefaultWindow; ++k) {
    EXPECT_EQ(w.at(x, kPastPlane + k - 1, w.tr.positions[static_cast<size_t>(t - k)]), 1.0f) << k;
  }
  EXPECT_EQ(w.at(x, kPastPlane + 4, w.tr.positions[0]), 0.0f);  // p0 = (1,1) is six steps ago
  EXPECT_EQ(w.plane_sum(x, kActionPlane + sim::kSouthEast), static_cast<float>(w.map.cells()));
}

TEST(Symmetry, EveryTransformIsABijectionOfCellsAndActions) {
  for (int sym = 0; sym < 8; ++sym) {
    std::set<int> cells, actions;
    for (int c = 0; c < 49; ++c) cells.insert(transform_cell(sym, 7, 7, c));
    for (int a = 0; a < sim::kNumActions; ++a) actions.insert(transform_action(sym, a));
    EXPECT_EQ(cells.size(), 49u) << sym;
    EXPECT_EQ(actions.size(), 9u) << sym;
    EXPECT_EQ(transform_action(sym, sim::kStay), sim::kStay);
    EXPECT_EQ(transform_cell(sym, 7, 7, 3 * 7 + 3), 3 * 7 + 3);  // the centre stays
  }
  EXPECT_EQ(symmetry_count(11, 11), 8);
  EXPECT_EQ(symmetry_count(7, 9), 4);
  for (int sym = 0; sym < 4; ++sym) {
    std::set<int> cells;
    for (int c = 0; c < 63; ++c) cells.insert(transform_cell(sym, 7, 9, c));
    EXPECT_EQ(cells.size(), 63u) << sym;
  }
}

TEST(Symmetry, ATransformedTrajectoryIsOneTheActorCouldWalkOnTheTransformedMap) {
  Walk w;
  for (int sym = 0; sym < 8; ++sym) {
    std::vector<uint8_t> walls(w.map.walls().size());
    for (int c = 0; c < w.map.cells(); ++c)
      walls[static_cast<size_t>(transform_cell(sym, 7, 7, c))] = w.map.wall(c) ? 1 : 0;
    const sim::Map m(7, 7, walls);
    for (int t = 0; t < w.tr.steps(); ++t) {
      const int from = transform_cell(sym, 7, 7, w.tr.positions[static_cast<size_t>(t)]);
      const int a = transform_action(sym, w.tr.actions[static_cast<size_t>(t)]);
      EXPECT_EQ(m.step(from, a),
                transform_cell(sym, 7, 7, w.tr.positions[static_cast<size_t>(t) + 1]))
          << "sym " << sym << " t " << t;
    }
  }
}

TEST(Symmetry, TransformInputMovesEveryPlaneAndPermutesTheActionPlanes) {
  Walk w;
  const int t = 3, planes = planes_for(kDefaultWindow), n = w.map.cells();
  Objects o;
  o.cells = {w.map.cell(4, 1), w.tr.target, w.map.cell(5, 1), w.map.cell(1, 5)};
  std::vector<float> x(static_cast<size_t>(planes * n)), y, scratch(x.size());
  encode(w.map, w.tr, t, o, kDefaultWindow, x.data());
  for (int sym = 0; sym < 8; ++sym) {
    y = x;
    transform_input(sym, 7, 7, planes, y.data(), scratch.data());
    const int moved = transform_action(sym, sim::kSouth);
    EXPECT_EQ(w.plane_sum(y, kActionPlane + moved), static_cast<float>(n)) << sym;
    for (int p = kObjectPlane; p < planes; ++p) {
      for (int c = 0; c < n; ++c) {
        EXPECT_EQ(w.at(y, p, transform_cell(sym, 7, 7, c)), w.at(x, p, c));
      }
    }
  }
}

}  // namespace
}  // namespace tom::sps
