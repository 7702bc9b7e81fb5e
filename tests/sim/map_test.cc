#include "sim/map.h"

#include <gtest/gtest.h>

#include "sim/base/error.h"

namespace tom::sim {
namespace {

// A 5x5 map: border walls, one interior wall at (2,2).
Map small_map() {
  std::vector<uint8_t> w(25, 0);
  for (int i = 0; i < 5; ++i) w[i] = w[20 + i] = w[i * 5] = w[i * 5 + 4] = 1;
  w[2 * 5 + 2] = 1;
  return Map(5, 5, w);
}

TEST(Map, CellIndexIsRowTimesWidthPlusColumn) {
  Map m = small_map();
  EXPECT_EQ(m.cell(2, 3), 13);
  EXPECT_EQ(m.row(13), 2);
  EXPECT_EQ(m.col(13), 3);
}

TEST(Map, MovesFollowTheSpecOrderAndWallsLeaveTheActorInPlace) {
  Map m = small_map();
  const int c = m.cell(1, 1);
  EXPECT_EQ(m.step(c, kNorth), c);  // border wall
  EXPECT_EQ(m.step(c, kEast), m.cell(1, 2));
  EXPECT_EQ(m.step(c, kSouth), m.cell(2, 1));
  EXPECT_EQ(m.step(c, kWest), c);
  EXPECT_EQ(m.step(c, kSouthEast), c);  // (2,2) is a wall
  EXPECT_EQ(m.step(c, kStay), c);
  EXPECT_FALSE(m.useful(c, kNorth));
  EXPECT_TRUE(m.useful(c, kStay));
}

TEST(Map, DiagonalMoveNeedsOnlyItsDestinationFree) {
  // (1,2) and (2,1) are walls, (2,2) free: the diagonal from (1,1) still works.
  std::vector<uint8_t> w(25, 0);
  for (int i = 0; i < 5; ++i) w[i] = w[20 + i] = w[i * 5] = w[i * 5 + 4] = 1;
  w[1 * 5 + 2] = w[2 * 5 + 1] = 1;
  Map m(5, 5, w);
  EXPECT_EQ(m.step(m.cell(1, 1), kSouthEast), m.cell(2, 2));
  EXPECT_EQ(m.distance(m.cell(1, 1), m.cell(3, 3)), 2);
}

TEST(Map, DistancesAndTowardMasksDescribeShortestPaths) {
  Map m = small_map();
  const int a = m.cell(1, 1), b = m.cell(3, 3);
  EXPECT_EQ(m.distance(a, b), 3);  // the diagonal through (2,2) is blocked
  EXPECT_EQ(m.distance(b, a), 3);
  const uint16_t mask = m.toward_mask(a, b);
  ASSERT_NE(mask, 0);
  for (int act = 0; act < kNumActions; ++act)
    if (mask >> act & 1) {
      EXPECT_EQ(m.distance(m.step(a, act), b), 2) << action_name(act);
    }
  EXPECT_EQ(m.toward_mask(b, b), 0);
}

TEST(Map, RejectsAWallMaskWithAnOpenBorder) {
  std::vector<uint8_t> w(25, 0);
  EXPECT_THROW(Map(5, 5, w), InputError);
  EXPECT_THROW(Map(5, 5, std::vector<uint8_t>(24, 1)), InputError);
}

TEST(MapGenerator, SameSettingsAndSeedGiveTheSameMap) {
  MapSettings s;
  EXPECT_EQ(generate_map(s, 42).walls(), generate_map(s, 42).walls());
  EXPECT_NE(generate_map(s, 42).walls(), generate_map(s, 43).walls());
}

TEST(MapGenerator, EveryMapIsConnectedAtLeastHalfFreeAndWalledAtTheBorder) {
  MapSettings s;
  for (uint64_t seed = 0; seed < 200; ++seed) {
    Map m = generate_map(s, seed);
    ASSERT_TRUE(m.connected()) << m.ascii();
    const int interior = (s.width - 2) * (s.height - 2);
    EXPECT_GE(static_cast<int>(m.free_cells().size()), interior / 2) << m.ascii();
    for (int c = 0; c < s.width; ++c) {
      EXPECT_TRUE(m.wall(m.cell(0, c)));
      EXPECT_TRUE(m.wall(m.cell(s.height - 1, c)));
    }
    // Some interior obstacles exist: at least two columns or segment cells.
    EXPECT_LE(static_cast<int>(m.free_cells().size()), interior - 2);
  }
}

TEST(MapGenerator, OtherSizesWork) {
  MapSettings s;
  s.width = 7;
  s.height = 9;
  s.max_segment_length = 4;
  Map m = generate_map(s, 3);
  EXPECT_EQ(m.width(), 7);
  EXPECT_EQ(m.height(), 9);
  EXPECT_TRUE(m.connected());
}

TEST(MapGenerator, BadSettingsAreRefusedWithTheFieldNamed) {
  MapSettings s;
  s.width = 4;
  try {
    validate(s);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("width"), std::string::npos);
  }
  s = MapSettings{};
  s.min_columns = 5;
  s.max_columns = 2;
  EXPECT_THROW(validate(s), InputError);
  s = MapSettings{};
  s.min_free_fraction = 0.0;
  EXPECT_THROW(validate(s), InputError);
}

TEST(MapGenerator, WallsTheInteriorCannotHoldAreRefusedButFeasibleOnesGenerate) {
  // All 1000 on an 11x11 map: no map in 10,000 attempts (issue 28).
  MapSettings s;
  s.min_segments = s.max_segments = s.min_columns = s.max_columns = 1000;
  try {
    validate(s);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("min segments and columns cannot be met"),
              std::string::npos)
        << e.what();
  }
  s = MapSettings{};
  s.min_segments = s.max_segments = 1000;  // segments alone
  EXPECT_THROW(validate(s), InputError);
  s = MapSettings{};
  s.min_columns = s.max_columns = 200;  // columns alone
  EXPECT_THROW(validate(s), InputError);
  // Only what provably cannot succeed is refused: crowded settings that do
  // generate, now and then, pass.
  for (const auto& [columns, segments] : {std::pair<int, int>{30, 2}, {2, 12}, {20, 8}}) {
    s = MapSettings{};
    s.min_columns = s.max_columns = columns;
    s.min_segments = s.max_segments = segments;
    EXPECT_NO_THROW(validate(s)) << columns << " columns, " << segments << " segments";
    EXPECT_NO_THROW(generate_map(s, 1)) << columns << " columns, " << segments << " segments";
  }
  s = MapSettings{};
  s.width = s.height = 64;
  s.min_columns = s.max_columns = 1000;
  EXPECT_NO_THROW(generate_map(s, 1));
}

}  // namespace
}  // namespace tom::sim
