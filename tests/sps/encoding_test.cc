// The 20-plane encoding, distractor placement and test conditions (SPEC §4).
#include "sps/encoding.h"

#include <gtest/gtest.h>

#include <set>

#include "sim/error.h"
#include "tests/sps/fixture.h"

namespace tom::sps {
namespace {

using testing::bordered_map;
using testing::fill_observations;

// 7x7 map, interior wall at (3,3). The actor walks (1,1) E (1,2) E (1,3)
// S (2,3) S (blocked: stays) SE (3,4) SE (4,5) S (5,5), the target.
struct Walk {
  sim::Map map = bordered_map(7, 7, {3 * 7 + 3});
  sim::FieldOfView view{map, sim::ViewSettings{}};
  sim::Trajectory tr;
  Walk() {
    tr.target = map.cell(5, 5);
    tr.simulations = 250;
    const int start = map.cell(1, 1);
    tr.positions = {static_cast<int16_t>(start)};
    for (int a : {sim::kEast, sim::kEast, sim::kSouth, sim::kSouth, sim::kSouthEast,
                  sim::kSouthEast, sim::kSouth}) {
      tr.actions.push_back(static_cast<uint8_t>(a));
      tr.positions.push_back(static_cast<int16_t>(map.step(tr.positions.back(), a)));
    }
    fill_observations(map, view, tr, true);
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
  std::vector<float> x(static_cast<size_t>(kPlanes * w.map.cells()), -1.0f);
  encode(w.map, w.tr, t, o, x.data());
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
  for (int c = 0; c < n; ++c) EXPECT_EQ(w.at(x, kWallPlane, c), w.map.wall(c) ? 1.0f : 0.0f);
  EXPECT_EQ(w.plane_sum(x, kCurrentPlane), 1.0f);
  EXPECT_EQ(w.at(x, kCurrentPlane, w.map.cell(2, 3)), 1.0f);
}

TEST(Encoding, FirstStepHasNoActionAndNoPast) {
  Walk w;
  Objects o;
  o.cells = {w.tr.target, w.map.cell(4, 1), w.map.cell(5, 1), w.map.cell(1, 5)};
  std::vector<float> x(static_cast<size_t>(kPlanes * w.map.cells()), -1.0f);
  encode(w.map, w.tr, 0, o, x.data());
  for (int p = kActionPlane; p < kObjectPlane; ++p) EXPECT_EQ(w.plane_sum(x, p), 0.0f);
  for (int p = kPastPlane; p < kWallPlane; ++p) EXPECT_EQ(w.plane_sum(x, p), 0.0f);
  EXPECT_EQ(w.at(x, kCurrentPlane, w.map.cell(1, 1)), 1.0f);
}

TEST(Encoding, LateStepFillsAllFivePastPlanesAndDropsTheSixth) {
  Walk w;
  const int t = 6;  // p6 = (4,5); p5..p1 are the five past positions, p0 is out of the window
  Objects o;
  o.cells = {w.tr.target, w.map.cell(4, 1), w.map.cell(5, 1), w.map.cell(1, 5)};
  std::vector<float> x(static_cast<size_t>(kPlanes * w.map.cells()), 0.0f);
  encode(w.map, w.tr, t, o, x.data());
  for (int k = 1; k <= kHistory; ++k) {
    EXPECT_EQ(w.at(x, kPastPlane + k - 1, w.tr.positions[static_cast<size_t>(t - k)]), 1.0f) << k;
  }
  EXPECT_EQ(w.at(x, kPastPlane + 4, w.tr.positions[0]), 0.0f);  // p0 = (1,1) is six steps ago
  EXPECT_EQ(w.plane_sum(x, kActionPlane + sim::kSouthEast), static_cast<float>(w.map.cells()));
}

TEST(Samples, OneSamplePerStepFromMinHistoryOn) {
  Walk w;
  sim::Dataset d;
  d.maps = {w.map};
  d.trajectories = {w.tr, w.tr};
  d.trajectories[1].simulations = 25;
  std::vector<SampleRef> s;
  append_samples(d, 0, 0, 0, &s);
  EXPECT_EQ(s.size(), 14u);
  s.clear();
  append_samples(d, 0, 2, 0, &s);
  EXPECT_EQ(s.size(), 10u);
  EXPECT_EQ(s.front().t, 2);
  s.clear();
  append_samples(d, 3, 0, 25, &s);
  ASSERT_EQ(s.size(), 7u);
  EXPECT_EQ(s.front().traj, 1);
  EXPECT_EQ(s.front().dataset, 3);
}

TEST(Placement, AvoidVisitedKeepsDistractorsOffTheTargetAndThePath) {
  Walk w;
  const int t = 3;
  const StepContext ctx = step_context(w.map, w.view, w.tr, t);
  const Condition global = parse_condition("global");
  std::set<int> target_planes;
  for (uint64_t seed = 0; seed < 200; ++seed) {
    sim::Rng rng(seed);
    Objects o;
    ASSERT_TRUE(place_objects(global, DistractorRule::kAvoidVisited, w.map, w.tr, t, ctx, rng, &o));
    std::set<int> distinct(o.cells.begin(), o.cells.end());
    EXPECT_EQ(distinct.size(), 4u);
    int targets = 0;
    for (int i = 0; i < kObjects; ++i) {
      const int c = o.cells[static_cast<size_t>(i)];
      EXPECT_FALSE(w.map.wall(c));
      if (c == w.tr.target) {
        ++targets;
        target_planes.insert(i);
      } else {
        EXPECT_FALSE(ctx.visited[static_cast<size_t>(c)]) << "distractor on visited cell " << c;
      }
    }
    EXPECT_EQ(targets, 1);
  }
  // The target's plane is random: every plane holds it for some seed.
  EXPECT_EQ(target_planes.size(), 4u);
}

TEST(Placement, AnyFreeMayUseVisitedCellsButNotTheCurrentOne) {
  Walk w;
  const int t = 3;
  const StepContext ctx = step_context(w.map, w.view, w.tr, t);
  const Condition global = parse_condition("global");
  bool on_visited = false;
  for (uint64_t seed = 0; seed < 400; ++seed) {
    sim::Rng rng(seed);
    Objects o;
    ASSERT_TRUE(place_objects(global, DistractorRule::kAnyFree, w.map, w.tr, t, ctx, rng, &o));
    for (int c : o.cells) {
      EXPECT_NE(c, w.tr.positions[t]);
      if (c != w.tr.target && ctx.visited[static_cast<size_t>(c)]) on_visited = true;
    }
  }
  EXPECT_TRUE(on_visited);
}

TEST(Placement, SameSeedGivesTheSamePlacement) {
  Walk w;
  const StepContext ctx = step_context(w.map, w.view, w.tr, 2);
  const Condition c = parse_condition("neglected-2-unseen");
  sim::Rng a(7), b(7);
  Objects oa, ob;
  ASSERT_TRUE(place_objects(c, DistractorRule::kAvoidVisited, w.map, w.tr, 2, ctx, a, &oa));
  ASSERT_TRUE(place_objects(c, DistractorRule::kAvoidVisited, w.map, w.tr, 2, ctx, b, &ob));
  EXPECT_EQ(oa.cells, ob.cells);
}

TEST(Conditions, HiddenPutsEveryDistractorInCellsAlreadyInView) {
  Walk w;
  const int t = 1;
  ASSERT_EQ(w.tr.seen[t], 0);
  const StepContext ctx = step_context(w.map, w.view, w.tr, t);
  const Condition c = parse_condition("hidden");
  EXPECT_TRUE(in_population(c, w.tr, t));
  for (uint64_t seed = 0; seed < 100; ++seed) {
    sim::Rng rng(seed);
    Objects o;
    ASSERT_TRUE(place_objects(c, DistractorRule::kAvoidVisited, w.map, w.tr, t, ctx, rng, &o));
    for (int cell : o.cells) {
      if (cell != w.tr.target) {
        EXPECT_TRUE(ctx.viewed[static_cast<size_t>(cell)]);
      }
    }
  }
  // Once the target is seen the sample is not in the hidden population.
  const int last = w.tr.steps() - 1;
  ASSERT_EQ(w.tr.seen[static_cast<size_t>(last)], 1);
  EXPECT_FALSE(in_population(c, w.tr, last));
}

TEST(Conditions, NeglectedKPutsKInTheWindowsViewAndTheRestNeverInView) {
  Walk w;
  const int t = 2;
  const StepContext ctx = step_context(w.map, w.view, w.tr, t);
  for (int k = 1; k <= 3; ++k) {
    const Condition c = parse_condition("neglected-" + std::to_string(k) + "-unseen");
    EXPECT_EQ(c.k, k);
    EXPECT_FALSE(c.seen);
    for (uint64_t seed = 0; seed < 50; ++seed) {
      sim::Rng rng(seed);
      Objects o;
      ASSERT_TRUE(place_objects(c, DistractorRule::kAvoidVisited, w.map, w.tr, t, ctx, rng, &o));
      int in_window = 0, never = 0;
      for (int cell : o.cells) {
        if (cell == w.tr.target) continue;
        in_window += ctx.window_viewed[static_cast<size_t>(cell)];
        never += ctx.viewed[static_cast<size_t>(cell)] ? 0 : 1;
      }
      EXPECT_EQ(in_window, k);
      EXPECT_EQ(never, 3 - k);
    }
  }
}

TEST(Conditions, AlignedKPutsKOnTheFuturePathAndSkipsWhenNoneIsLeft) {
  Walk w;
  const int t = 1;  // future: (1,3), (2,3), (2,3), (3,4), (4,5), (5,5) = the target
  const StepContext ctx = step_context(w.map, w.view, w.tr, t);
  const Condition c1 = parse_condition("aligned-1-unseen");
  for (uint64_t seed = 0; seed < 50; ++seed) {
    sim::Rng rng(seed);
    Objects o;
    ASSERT_TRUE(place_objects(c1, DistractorRule::kAvoidVisited, w.map, w.tr, t, ctx, rng, &o));
    int on_path = 0, never = 0;
    for (int cell : o.cells) {
      if (cell == w.tr.target) continue;
      on_path += ctx.future[static_cast<size_t>(cell)];
      never += ctx.viewed[static_cast<size_t>(cell)] ? 0 : 1;
    }
    EXPECT_GE(on_path, 1);
    EXPECT_GE(never, 2);
  }
  // At the last step the only future cell is the target: nothing to align.
  const int last = w.tr.steps() - 1;
  const StepContext end = step_context(w.map, w.view, w.tr, last);
  sim::Rng rng(1);
  Objects o;
  EXPECT_FALSE(place_objects(parse_condition("aligned-1-seen"), DistractorRule::kAvoidVisited,
                             w.map, w.tr, last, end, rng, &o));
}

TEST(Conditions, SeenAndUnseenSplitThePopulation) {
  Walk w;
  const Condition seen = parse_condition("aligned-2-seen");
  const Condition unseen = parse_condition("aligned-2-unseen");
  for (int t = 0; t < w.tr.steps(); ++t) {
    EXPECT_NE(in_population(seen, w.tr, t), in_population(unseen, w.tr, t)) << t;
  }
}

TEST(Conditions, UnknownNamesAreRefusedWithTheName) {
  for (const char* bad :
       {"neglected-4-seen", "aligned-1", "hidden-1", "agent-", "agent-x", "Global", ""}) {
    try {
      parse_condition(bad);
      ADD_FAILURE() << "accepted '" << bad << "'";
    } catch (const sim::InputError& e) {
      EXPECT_NE(std::string(e.what()).find(std::string("'") + bad + "'"), std::string::npos)
          << e.what();
    }
  }
  EXPECT_EQ(parse_condition("agent-150").simulations, 150u);
}

}  // namespace
}  // namespace tom::sps
