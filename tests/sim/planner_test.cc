#include "sim/planner.h"

#include <gtest/gtest.h>

#include "sim/base/error.h"

namespace tom::sim {
namespace {

// 1x9 corridor: free cells (1,1)..(1,9) in an 11x3 frame.
Map corridor() {
  std::vector<uint8_t> w(33, 1);
  for (int c = 1; c <= 9; ++c) w[11 + c] = 0;
  return Map(11, 3, w);
}

TEST(Pomcp, WalksTheShortestPathWhenTheTargetIsKnown) {
  MapSettings ms;
  Map m = generate_map(ms, 11);
  FieldOfView v(m, ViewSettings{});
  PlannerSettings ps;
  Pomcp pomcp(m, v, ps, 1.0);
  Rng rng(3);
  const int start = m.free_cells().front(), target = m.free_cells().back();
  Belief b(m, start);
  // Force a point mass: observe the target from next to it.
  for (int c : m.free_cells())
    if (c != target && v.sees(c, target)) {
      b.observe(v, c, target, 1.0);
      break;
    }
  int pos = start, steps = 0;
  while (pos != target && steps < 60) {
    const int a = pomcp.plan(pos, b, rng);
    ASSERT_TRUE(m.toward_mask(pos, target) >> a & 1)
        << "step " << steps << " action " << action_name(a) << " is not on a shortest path";
    pos = m.step(pos, a);
    ++steps;
  }
  EXPECT_EQ(steps, m.distance(start, target));
}

TEST(Pomcp, AgreesWithTheExactChoiceOnATwoHypothesisCorridor) {
  // Target at one end (p = 0.8) or the other (p = 0.2), actor in the middle,
  // view radius 1. Exactly: going west first costs 0.8*4 + 0.2*12 = 5.6
  // expected steps, going east first 10.4, so west is optimal.
  Map m = corridor();
  FieldOfView v(m, ViewSettings{1, false});
  const int mid = m.cell(1, 5);
  Belief b(m, mid);
  // Zero out cells 2..8 with two "nothing" looks (the middle is the start).
  b.observe(v, m.cell(1, 3), kNothing, 1.0);
  b.observe(v, m.cell(1, 7), kNothing, 1.0);
  // Now only (1,1) and (1,9) remain, at 1/2 each; tilt them 0.8/0.2 with a
  // detection-0.75 miss at the east end: 0.5 vs 0.125 -> 0.8 / 0.2.
  b.observe(v, m.cell(1, 8), kNothing, 0.75);
  ASSERT_NEAR(b[m.cell(1, 1)], 0.8, 1e-12);
  PlannerSettings ps;
  ps.simulations = 2000;
  int west = 0;
  for (uint64_t seed = 0; seed < 10; ++seed) {
    Pomcp pomcp(m, v, ps, 1.0);
    Rng rng(seed);
    west += pomcp.plan(mid, b, rng) == kWest;
  }
  EXPECT_GE(west, 9);
}

TEST(Pomcp, SameSeedGivesTheSameActionsAndValues) {
  Map m = generate_map(MapSettings{}, 4);
  FieldOfView v(m, ViewSettings{});
  const int start = m.free_cells()[3];
  Belief b(m, start);
  b.observe(v, start, kNothing, 1.0);
  Pomcp p1(m, v, PlannerSettings{}, 1.0), p2(m, v, PlannerSettings{}, 1.0);
  Rng r1(9), r2(9);
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(p1.plan(start, b, r1), p2.plan(start, b, r2));
    for (int a = 0; a < kNumActions; ++a) EXPECT_EQ(p1.root_value(a), p2.root_value(a));
  }
}

TEST(Pomcp, SpendsExactlyTheConfiguredSimulations) {
  Map m = generate_map(MapSettings{}, 4);
  FieldOfView v(m, ViewSettings{});
  const int start = m.free_cells()[3];
  Belief b(m, start);
  PlannerSettings ps;
  ps.simulations = 77;
  Pomcp p(m, v, ps, 1.0);
  Rng rng(1);
  p.plan(start, b, rng);
  int visits = 0;
  for (int a = 0; a < kNumActions; ++a) visits += p.root_visits(a);
  EXPECT_EQ(visits, 77);
  EXPECT_LE(p.last_tree_nodes(), 78);
}

TEST(Pomcp, NeverChoosesAMoveIntoAWall) {
  Map m = corridor();
  FieldOfView v(m, ViewSettings{1, false});
  const int start = m.cell(1, 1);
  Belief b(m, start);
  Pomcp p(m, v, PlannerSettings{}, 1.0);
  Rng rng(2);
  for (int i = 0; i < 20; ++i) EXPECT_TRUE(m.useful(start, p.plan(start, b, rng)));
}

TEST(Pomcp, RefusesBadSettings) {
  PlannerSettings ps;
  ps.simulations = 0;
  EXPECT_THROW(validate(ps), InputError);
  ps = PlannerSettings{};
  ps.discount = 1.5;
  EXPECT_THROW(validate(ps), InputError);
  ps = PlannerSettings{};
  ps.toward_probability = -0.1;
  EXPECT_THROW(validate(ps), InputError);
  EXPECT_THROW(parse_rollout("greedy"), InputError);
  EXPECT_EQ(parse_rollout("random"), Rollout::kRandom);
}

}  // namespace
}  // namespace tom::sim
