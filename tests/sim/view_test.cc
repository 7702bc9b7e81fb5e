#include "sim/view.h"

#include <gtest/gtest.h>

#include "sim/base/error.h"

namespace tom::sim {
namespace {

Map open_map(int w, int h) {
  std::vector<uint8_t> walls(static_cast<size_t>(w) * h, 0);
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c)
      if (r == 0 || c == 0 || r == h - 1 || c == w - 1) walls[static_cast<size_t>(r) * w + c] = 1;
  return Map(w, h, walls);
}

TEST(FieldOfView, IsTheFiveByFiveSquareAroundTheActor) {
  Map m = open_map(11, 11);
  FieldOfView v(m, ViewSettings{});
  EXPECT_EQ(v.visible(m.cell(5, 5)).size(), 25u);
  EXPECT_TRUE(v.sees(m.cell(5, 5), m.cell(3, 7)));
  EXPECT_FALSE(v.sees(m.cell(5, 5), m.cell(2, 5)));
}

TEST(FieldOfView, IsClippedAtTheBorder) {
  Map m = open_map(11, 11);
  FieldOfView v(m, ViewSettings{});
  EXPECT_EQ(v.visible(m.cell(1, 1)).size(), 16u);  // rows 0..3 x cols 0..3
}

TEST(FieldOfView, RadiusIsASetting) {
  Map m = open_map(11, 11);
  FieldOfView v(m, ViewSettings{1, false});
  EXPECT_EQ(v.visible(m.cell(5, 5)).size(), 9u);
  FieldOfView v0(m, ViewSettings{0, false});
  EXPECT_EQ(v0.visible(m.cell(5, 5)).size(), 1u);
  EXPECT_THROW(FieldOfView(m, ViewSettings{-1, false}), InputError);
}

TEST(FieldOfView, OcclusionHidesCellsBehindAWall) {
  Map base = open_map(11, 11);
  std::vector<uint8_t> walls = base.walls();
  walls[static_cast<size_t>(base.cell(5, 6))] = 1;
  Map m(11, 11, walls);
  FieldOfView open(m, ViewSettings{2, false});
  FieldOfView occl(m, ViewSettings{2, true});
  EXPECT_TRUE(open.sees(m.cell(5, 5), m.cell(5, 7)));
  EXPECT_FALSE(occl.sees(m.cell(5, 5), m.cell(5, 7)));
  EXPECT_TRUE(occl.sees(m.cell(5, 5), m.cell(5, 6)));  // the wall itself is seen
  EXPECT_TRUE(occl.sees(m.cell(5, 5), m.cell(3, 5)));
}

}  // namespace
}  // namespace tom::sim
