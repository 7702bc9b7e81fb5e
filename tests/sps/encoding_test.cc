// The 20-plane encoding, distractor placement and test conditions (SPEC §4).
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

TEST(Samples, OneSamplePerStepFromMinHistoryOnPlusTheFinalStep) {
  Walk w;
  sim::Dataset d;
  d.maps = {w.map};
  d.trajectories = {w.tr, w.tr};
  d.trajectories[1].simulations = 25;
  std::vector<SampleRef> s;
  append_samples(d, 0, SampleOptions{0, false, kDefaultWindow}, 0, &s);
  EXPECT_EQ(s.size(), 14u);
  s.clear();
  append_samples(d, 0, SampleOptions{0, true, kDefaultWindow}, 0, &s);
  EXPECT_EQ(s.size(), 16u);
  EXPECT_EQ(s[7].t, 7);  // t = T of the first trajectory
  s.clear();
  append_samples(d, 0, SampleOptions{2, false, kDefaultWindow}, 0, &s);
  EXPECT_EQ(s.size(), 10u);
  EXPECT_EQ(s.front().t, 2);
  s.clear();
  append_samples(d, 3, SampleOptions{0, false, kDefaultWindow}, 25, &s);
  ASSERT_EQ(s.size(), 7u);
  EXPECT_EQ(s.front().traj, 1);
  EXPECT_EQ(s.front().dataset, 3);
}

TEST(Samples, ACappedTrajectoryHasNoFinalStep) {
  Walk w;
  sim::Dataset d;
  d.maps = {w.map};
  d.trajectories = {w.tr};
  d.trajectories[0].reached = false;
  std::vector<SampleRef> s;
  append_samples(d, 0, SampleOptions{0, true, kDefaultWindow}, 0, &s);
  EXPECT_EQ(s.size(), 7u);
}

TEST(Samples, TheFinalStepIsLabelledStayOnTheTarget) {
  Walk w;
  const int T = w.tr.steps();
  EXPECT_EQ(action_label(w.tr, T), sim::kStay);
  EXPECT_EQ(position_label(w.tr, T), w.tr.target);
  EXPECT_EQ(action_label(w.tr, 2), w.tr.actions[2]);
  EXPECT_EQ(position_label(w.tr, 2), w.tr.positions[3]);
}

TEST(Phases, SplitTheTrajectoryAtTheFirstSighting) {
  Walk w;
  // The target (5,5) first falls in the 5x5 view at (3,4), step 5.
  int first = -1;
  for (int t = 0; t < w.tr.steps(); ++t) {
    if (w.tr.seen[static_cast<size_t>(t)] && first < 0) first = t;
  }
  ASSERT_EQ(first, 5);
  for (int t = 0; t < first; ++t) EXPECT_EQ(phase_of(w.tr, t), Phase::kUnseen) << t;
  EXPECT_EQ(phase_of(w.tr, first), Phase::kSighting);
  for (int t = first + 1; t < w.tr.steps(); ++t) EXPECT_EQ(phase_of(w.tr, t), Phase::kLater) << t;
  EXPECT_EQ(phase_of(w.tr, w.tr.steps()), Phase::kFinal);
}

TEST(Phases, NamesRoundTripAndUnknownOnesAreRefused) {
  for (int i = 0; i < kPhases; ++i) {
    const Phase p = static_cast<Phase>(i);
    EXPECT_EQ(parse_phase(phase_name(p)), p);
  }
  try {
    parse_phase("before");
    ADD_FAILURE() << "accepted 'before'";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("'before'"), std::string::npos);
  }
}

TEST(Context, WindowSetsCoverOnlyTheStepsTheInputShows) {
  Walk w;
  const int t = 6;  // window steps 1..5 (and 6 itself); p0 = (1,1) is outside
  const StepContext all = step_context(w.map, w.view, w.tr, t, kDefaultWindow);
  const StepContext two = step_context(w.map, w.view, w.tr, t, 2);
  const size_t start = static_cast<size_t>(w.map.cell(1, 1));
  EXPECT_TRUE(all.visited[start]);
  EXPECT_FALSE(all.window_stood[start]);
  EXPECT_TRUE(all.window_stood[static_cast<size_t>(w.map.cell(1, 2))]);    // p1
  EXPECT_FALSE(all.window_stood[static_cast<size_t>(w.tr.positions[6])]);  // the current cell
  EXPECT_FALSE(two.window_stood[static_cast<size_t>(w.map.cell(1, 2))]);   // p1 is 5 steps ago
  EXPECT_TRUE(two.window_stood[static_cast<size_t>(w.tr.positions[5])]);   // p5 = (3,4)
  // (0,0) is in view only from the start and (1,2): viewed ever, in the
  // 5-step window (from p1), not in the 2-step one.
  EXPECT_TRUE(all.window_viewed[static_cast<size_t>(w.map.cell(0, 0))]);
  EXPECT_FALSE(two.window_viewed[static_cast<size_t>(w.map.cell(0, 0))]);
  EXPECT_TRUE(all.viewed[static_cast<size_t>(w.map.cell(0, 0))]);
  // The current view and what was viewed before it.
  EXPECT_TRUE(all.current_view[static_cast<size_t>(w.tr.target)]);
  EXPECT_TRUE(all.viewed_before[static_cast<size_t>(w.tr.target)]);  // seen from (3,4) at t=5
  const StepContext at5 = step_context(w.map, w.view, w.tr, 5, kDefaultWindow);
  EXPECT_TRUE(at5.current_view[static_cast<size_t>(w.tr.target)]);
  EXPECT_FALSE(at5.viewed_before[static_cast<size_t>(w.tr.target)]);
  EXPECT_FALSE(at5.window_viewed_before[static_cast<size_t>(w.tr.target)]);
  // Future path: p7 = the target only at t = 6.
  EXPECT_TRUE(all.future[static_cast<size_t>(w.tr.target)]);
  EXPECT_FALSE(all.future[static_cast<size_t>(w.tr.positions[5])]);
}

TEST(Placement, AvoidVisitedKeepsDistractorsOffTheTargetAndThePath) {
  Walk w;
  const int t = 3;
  const StepContext ctx = step_context(w.map, w.view, w.tr, t, kDefaultWindow);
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
  const StepContext ctx = step_context(w.map, w.view, w.tr, t, kDefaultWindow);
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
  const StepContext ctx = step_context(w.map, w.view, w.tr, 2, kDefaultWindow);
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
  const StepContext ctx = step_context(w.map, w.view, w.tr, t, kDefaultWindow);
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

TEST(Conditions, NeglectedKPutsKOnCellsStoodOnInTheWindowAndTheRestElsewhere) {
  Walk w;
  const int t = 4;  // stood on (1,1), (1,2), (1,3), (2,3)=current: three cells behind
  const StepContext ctx = step_context(w.map, w.view, w.tr, t, kDefaultWindow);
  for (int k = 1; k <= 3; ++k) {
    for (const char* seen : {"-seen", "-unseen"}) {
      const Condition c = parse_condition("neglected-" + std::to_string(k) + seen);
      EXPECT_EQ(c.k, k);
      EXPECT_EQ(c.kind, Condition::kNeglected);
    }
    const Condition c = parse_condition("neglected-" + std::to_string(k) + "-unseen");
    for (uint64_t seed = 0; seed < 50; ++seed) {
      for (DistractorRule rule : {DistractorRule::kAnyFree, DistractorRule::kAvoidVisited}) {
        sim::Rng rng(seed);
        Objects o;
        ASSERT_TRUE(place_objects(c, rule, w.map, w.tr, t, ctx, rng, &o));
        int stood = 0;
        for (int cell : o.cells) {
          if (cell == w.tr.target) continue;
          EXPECT_NE(cell, w.tr.positions[static_cast<size_t>(t)]);
          stood += ctx.window_stood[static_cast<size_t>(cell)];
        }
        EXPECT_EQ(stood, k);
      }
    }
  }
  // At t = 0 nothing has been stood on yet: not placeable.
  const StepContext first = step_context(w.map, w.view, w.tr, 0, kDefaultWindow);
  sim::Rng rng(1);
  Objects o;
  EXPECT_FALSE(place_objects(parse_condition("neglected-1-unseen"), DistractorRule::kAnyFree, w.map,
                             w.tr, 0, first, rng, &o));
}

TEST(Conditions, ViewedKPutsKInTheWindowsViewAndTheRestNeverInView) {
  Walk w;
  const int t = 2;
  const StepContext ctx = step_context(w.map, w.view, w.tr, t, kDefaultWindow);
  for (int k = 1; k <= 3; ++k) {
    const Condition c = parse_condition("viewed-" + std::to_string(k) + "-unseen");
    EXPECT_EQ(c.kind, Condition::kViewed);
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

TEST(Conditions, HiddenHistoryUsesEveryCellEverInViewAndHiddenOnlyTheWindow) {
  Walk w;
  const int t = 6;  // a one-step window sees from (3,4) and (4,5) only
  const StepContext one = step_context(w.map, w.view, w.tr, t, 1);
  const Condition hidden = parse_condition("hidden");
  const Condition history = parse_condition("hidden-history");
  EXPECT_EQ(history.kind, Condition::kHiddenHistory);
  bool outside_window = false;
  for (uint64_t seed = 0; seed < 200; ++seed) {
    sim::Rng a(seed), b(seed);
    Objects oh, ov;
    ASSERT_TRUE(place_objects(hidden, DistractorRule::kAnyFree, w.map, w.tr, t, one, a, &oh));
    ASSERT_TRUE(place_objects(history, DistractorRule::kAnyFree, w.map, w.tr, t, one, b, &ov));
    for (int cell : oh.cells) {
      if (cell != w.tr.target) {
        EXPECT_TRUE(one.window_viewed[static_cast<size_t>(cell)]);
      }
    }
    for (int cell : ov.cells) {
      if (cell == w.tr.target) continue;
      EXPECT_TRUE(one.viewed[static_cast<size_t>(cell)]);
      outside_window = outside_window || !one.window_viewed[static_cast<size_t>(cell)];
    }
  }
  EXPECT_TRUE(outside_window);
}

TEST(Conditions, AlignedKPutsKOnTheFuturePathAndSkipsWhenNoneIsLeft) {
  Walk w;
  const int t = 1;  // future: (1,3), (2,3), (2,3), (3,4), (4,5), (5,5) = the target
  const StepContext ctx = step_context(w.map, w.view, w.tr, t, kDefaultWindow);
  const Condition c1 = parse_condition("aligned-1-unseen");
  for (uint64_t seed = 0; seed < 50; ++seed) {
    sim::Rng rng(seed);
    Objects o;
    ASSERT_TRUE(place_objects(c1, DistractorRule::kAvoidVisited, w.map, w.tr, t, ctx, rng, &o));
    int on_path = 0;
    for (int cell : o.cells) {
      if (cell == w.tr.target) continue;
      on_path += ctx.future[static_cast<size_t>(cell)];
    }
    EXPECT_EQ(on_path, 1);
  }
  // At the last step the only future cell is the target: nothing to align.
  const int last = w.tr.steps() - 1;
  const StepContext end = step_context(w.map, w.view, w.tr, last, kDefaultWindow);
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

TEST(Conditions, UnknownNamesAreRefusedWithTheName) {
  for (const char* bad : {"neglected-4-seen", "aligned-1", "hidden-1", "agent-", "agent-x",
                          "Global", "", "viewed-0-seen", "hidden-window"}) {
    try {
      parse_condition(bad);
      ADD_FAILURE() << "accepted '" << bad << "'";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(std::string("'") + bad + "'"), std::string::npos)
          << e.what();
    }
  }
  EXPECT_EQ(parse_condition("agent-150").simulations, 150u);
}

}  // namespace
}  // namespace tom::sps
