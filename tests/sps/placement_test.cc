// The step context, test conditions, distractor placement and the observers
// (SPEC §4), on hand-made trajectories whose answers are known.
#include "sps/placement.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <set>

#include "sim/base/error.h"
#include "tests/sps/fixture.h"

namespace tom::sps {
namespace {

using testing::bordered_map;
using testing::fill_observations;
using testing::Walk;

// 11x11 open map. The actor walks east along row 1 from (1,1) to (1,9), then
// south down column 9 to the target at (9,9), which it first sees from (7,9).
struct Corridor {
  sim::Map map = bordered_map(11, 11);
  sim::FieldOfView view{map, sim::ViewSettings{}};
  sim::Trajectory tr;
  Corridor() {
    tr.target = map.cell(9, 9);
    tr.simulations = 250;
    tr.positions = {static_cast<int16_t>(map.cell(1, 1))};
    for (int i = 0; i < 8; ++i) step(sim::kEast);
    for (int i = 0; i < 8; ++i) step(sim::kSouth);
    tr.reached = true;
    fill_observations(map, view, tr, true);
  }
  void step(int a) {
    tr.actions.push_back(static_cast<uint8_t>(a));
    tr.positions.push_back(static_cast<int16_t>(map.step(tr.positions.back(), a)));
  }
  int at(int t) const { return tr.positions[static_cast<size_t>(t)]; }
  // Chebyshev distance <= 2 from any position in steps [from, to].
  bool in_view_of(int cell, int from, int to) const {
    for (int s = std::max(0, from); s <= to; ++s) {
      const int p = at(s);
      if (std::abs(p / 11 - cell / 11) <= 2 && std::abs(p % 11 - cell % 11) <= 2) return true;
    }
    return false;
  }
};

Objects objects(int a, int b, int c, int d) {
  Objects o;
  o.cells = {a, b, c, d};
  return o;
}

TEST(IdealObserver, BeforeTheSightingPicksAmongObjectsNeverInViewWithinTheWindow) {
  Corridor w;
  const int t = 8;  // at (1,9); the window shows (1,4)..(1,9)
  ASSERT_EQ(phase_of(w.tr, t), Phase::kUnseen);
  const StepContext ctx = step_context(w.map, w.view, w.tr, t, kDefaultWindow);
  const int target = w.tr.target;
  // (2,5) is in view now; (3,1) only from the start, outside the window;
  // (8,2) never.
  const Objects o = objects(w.map.cell(2, 5), target, w.map.cell(3, 1), w.map.cell(8, 2));
  EXPECT_DOUBLE_EQ(ideal_observer(Phase::kUnseen, o, target, ctx, false), 1.0 / 3);
  EXPECT_DOUBLE_EQ(ideal_observer(Phase::kUnseen, o, target, ctx, true), 1.0 / 2);
  EXPECT_DOUBLE_EQ(agnostic_observer(Phase::kUnseen, o, target, ctx), 1.0 / 3);
  // At (6,9), t = 13, row 8 comes into view: (8,7) is ruled out only for an
  // observer told that the target is still unseen.
  const StepContext at13 = step_context(w.map, w.view, w.tr, 13, kDefaultWindow);
  const Objects fresh = objects(w.map.cell(8, 7), target, w.map.cell(3, 1), w.map.cell(8, 2));
  EXPECT_DOUBLE_EQ(ideal_observer(Phase::kUnseen, fresh, target, at13, false), 1.0 / 3);
  EXPECT_DOUBLE_EQ(agnostic_observer(Phase::kUnseen, fresh, target, at13), 1.0 / 4);
  // (3,1) was in view from the start, before the window: the ceiling rules it out.
  EXPECT_DOUBLE_EQ(agnostic_observer(Phase::kUnseen, fresh, target, at13, true), 1.0 / 3);
  // Every distractor in view within the window: the target is certain.
  const Objects seen_all = objects(w.map.cell(2, 5), w.map.cell(3, 7), target, w.map.cell(1, 4));
  EXPECT_DOUBLE_EQ(ideal_observer(Phase::kUnseen, seen_all, target, ctx, false), 1.0);
}

TEST(IdealObserver, AtTheSightingPicksAmongNewlyViewedObjectsInTheCurrentView) {
  Corridor w;
  const int t = 14;  // at (7,9): the target (9,9) comes into view
  ASSERT_EQ(phase_of(w.tr, t), Phase::kSighting);
  const StepContext ctx = step_context(w.map, w.view, w.tr, t, kDefaultWindow);
  const int target = w.tr.target;
  // (9,7) is new in view too; (7,7) was in view from (6,9); (2,2) is not in view.
  const Objects o = objects(w.map.cell(9, 7), w.map.cell(7, 7), target, w.map.cell(2, 2));
  EXPECT_DOUBLE_EQ(ideal_observer(Phase::kSighting, o, target, ctx, false), 1.0 / 2);
  const Objects only = objects(w.map.cell(7, 7), w.map.cell(5, 8), target, w.map.cell(2, 2));
  EXPECT_DOUBLE_EQ(ideal_observer(Phase::kSighting, only, target, ctx, false), 1.0);
  EXPECT_DOUBLE_EQ(ideal_observer(Phase::kLater, only, target, ctx, false), 1.0);
  // Not told that this is the sighting, the observer cannot use the current
  // view: (9,7), the target and (2,2) were never in view before t.
  EXPECT_DOUBLE_EQ(agnostic_observer(Phase::kSighting, o, target, ctx), 1.0 / 3);
  EXPECT_DOUBLE_EQ(agnostic_observer(Phase::kSighting, only, target, ctx), 1.0 / 2);
  EXPECT_DOUBLE_EQ(ideal_observer(Phase::kFinal, only, target, ctx, true), 1.0);
}

TEST(MotionObserver, AfterTheSightingPicksAmongSeenObjectsEveryMoveHasApproached) {
  Corridor w;
  const int t = 15;  // at (8,9), one step after the target (9,9) came into view
  ASSERT_EQ(phase_of(w.tr, t), Phase::kLater);
  const StepContext ctx = step_context(w.map, w.view, w.tr, t, kDefaultWindow);
  const int target = w.tr.target;
  auto motion = [&](const Objects& o) {
    return motion_observer(o, target, ctx, w.map, w.view, w.tr, t, kDefaultWindow);
  };
  // (9,8) came into view with the target and the step south approached both;
  // (5,7) was in view from (3,9) on and moving south has not brought the actor
  // closer to it; (2,2) was never in view within the window.
  EXPECT_DOUBLE_EQ(motion(objects(w.map.cell(9, 8), target, w.map.cell(5, 7), w.map.cell(2, 2))),
                   1.0 / 2);
  EXPECT_DOUBLE_EQ(motion(objects(w.map.cell(5, 7), target, w.map.cell(2, 2), w.map.cell(1, 5))),
                   1.0);
}

TEST(MotionObserver, BeforeTheSightingADistractorTheActorHappensToApproachMisleadsIt) {
  Corridor w;
  const int t = 12;  // at (5,9); the target is not in view yet
  ASSERT_EQ(phase_of(w.tr, t), Phase::kUnseen);
  const StepContext ctx = step_context(w.map, w.view, w.tr, t, kDefaultWindow);
  const int target = w.tr.target;
  // (6,8) came into view from (4,9) and the step to (5,9) approached it: the
  // observer bets on it (the agnostic observer rules it out instead).
  const Objects lure = objects(w.map.cell(6, 8), target, w.map.cell(1, 2), w.map.cell(2, 3));
  EXPECT_DOUBLE_EQ(motion_observer(lure, target, ctx, w.map, w.view, w.tr, t, kDefaultWindow), 0.0);
  EXPECT_DOUBLE_EQ(agnostic_observer(Phase::kUnseen, lure, target, ctx), 1.0 / 3);
  // No object approached: it is the agnostic window observer.
  const Objects none = objects(w.map.cell(5, 7), target, w.map.cell(1, 2), w.map.cell(2, 3));
  EXPECT_DOUBLE_EQ(motion_observer(none, target, ctx, w.map, w.view, w.tr, t, kDefaultWindow),
                   agnostic_observer(Phase::kUnseen, none, target, ctx));
  EXPECT_DOUBLE_EQ(agnostic_observer(Phase::kUnseen, none, target, ctx), 1.0 / 3);
}

sim::Dataset corridor_dataset(const Corridor& w) {
  sim::Dataset d;
  d.settings.map.width = 11;
  d.settings.map.height = 11;
  d.settings.simulations = {250};
  d.maps = {w.map};
  d.trajectories = {w.tr};
  return d;
}

TEST(IdealObserver, HiddenAndNeglectedThreeLeaveOnlyTheTargetBeforeTheSighting) {
  Corridor w;
  const sim::Dataset d = corridor_dataset(w);
  TrainSettings s;
  const nlohmann::json b = observer_bound({&d}, {"hidden", "neglected-3-unseen"}, {}, s, 3);
  EXPECT_DOUBLE_EQ(b["conditions"]["hidden"]["bound"].get<double>(), 1.0);
  EXPECT_EQ(b["conditions"]["hidden"]["samples"].get<int>(), 14);  // t = 0..13
  EXPECT_EQ(b["conditions"]["hidden"]["skipped"].get<int>(), 0);
  // Stood-on cells exist from t = 3 on (three behind the current cell).
  EXPECT_EQ(b["conditions"]["neglected-3-unseen"]["samples"].get<int>(), 11);
  EXPECT_DOUBLE_EQ(b["conditions"]["neglected-3-unseen"]["bound"].get<double>(), 1.0);
}

TEST(IdealObserver, GlobalBoundMatchesAGeometricRecount) {
  Corridor w;
  const sim::Dataset d = corridor_dataset(w);
  const Corpus c = make_corpus({&d}, "test");
  std::vector<SampleRef> refs;
  append_samples(d, 0, SampleOptions{}, 0, &refs);
  ASSERT_EQ(refs.size(), 17u);  // t = 0..16, the final step included
  const PlacedSet s = place_all(c, refs, parse_condition("global"), TrainSettings{}, 11, true);
  ASSERT_EQ(s.refs.size(), 17u);
  for (size_t i = 0; i < s.refs.size(); ++i) {
    const int t = s.refs[i].t;
    double expect = 1.0;
    if (s.phases[i] == Phase::kUnseen || s.phases[i] == Phase::kSighting) {
      int n = 0;
      for (int cell : s.objects[i].cells) {
        const bool ok =
            s.phases[i] == Phase::kUnseen
                ? !w.in_view_of(cell, t - kDefaultWindow, t)
                : w.in_view_of(cell, t, t) && !w.in_view_of(cell, t - kDefaultWindow, t - 1);
        n += ok ? 1 : 0;
      }
      expect = 1.0 / n;
    }
    EXPECT_FLOAT_EQ(s.bound[i], static_cast<float>(expect)) << "t " << t;
    EXPECT_GE(s.bound_history[i], s.bound[i]) << "t " << t;
    EXPECT_LE(s.bound_agnostic[i], s.bound[i]) << "t " << t;
    EXPECT_LE(s.bound_agnostic[i], s.ceiling[i]) << "t " << t;
    EXPECT_LE(s.ceiling[i], s.bound_history[i]) << "t " << t;
  }
  EXPECT_EQ(s.phases.back(), Phase::kFinal);
}

TEST(IdealObserver, PhaseEntriesAddUpToTheCondition) {
  const sim::Dataset d = testing::make_dataset(4, 6, 5, true, 9);
  TrainSettings s;
  const nlohmann::json b = observer_bound({&d}, {"all"}, {}, s, 2);
  for (auto it = b["conditions"].begin(); it != b["conditions"].end(); ++it) {
    const auto& e = it.value();
    int n = 0;
    double sum = 0;
    for (auto p = e["phases"].begin(); p != e["phases"].end(); ++p) {
      const int k = p.value()["samples"].get<int>();
      n += k;
      if (k) sum += k * p.value()["bound"].get<double>();
      if (k && (p.key() == "later" || p.key() == "final")) {
        EXPECT_DOUBLE_EQ(p.value()["bound"].get<double>(), 1.0);
      }
    }
    ASSERT_EQ(n, e["samples"].get<int>()) << it.key();
    if (n) {
      EXPECT_NEAR(sum / n, e["bound"].get<double>(), 1e-12) << it.key();
    }
  }
  // Same seed, same numbers; the phases asked for are the ones reported.
  EXPECT_EQ(observer_bound({&d}, {"all"}, {}, s, 2), b);
  const nlohmann::json two = observer_bound({&d}, {"global"}, {"sighting", "unseen"}, s, 2);
  EXPECT_EQ(two["conditions"]["global"]["phases"].size(), 2u);
  EXPECT_EQ(two["conditions"]["global"]["bound"], b["conditions"]["global"]["bound"]);
}

TEST(IdealObserver, BadNamesAndWindowsAreRefused) {
  const sim::Dataset d = testing::make_dataset(2, 3, 5, true, 9);
  TrainSettings s;
  EXPECT_THROW(observer_bound({&d}, {"hidden-2"}, {}, s, 1), InputError);
  EXPECT_THROW(observer_bound({&d}, {"global"}, {"before"}, s, 1), InputError);
  s.window = 0;
  EXPECT_THROW(observer_bound({&d}, {"global"}, {}, s, 1), InputError);
  s.window = d.settings.episode.step_cap + 1;
  EXPECT_THROW(observer_bound({&d}, {"global"}, {}, s, 1), InputError);
  s.window = 12;
  EXPECT_NO_THROW(observer_bound({&d}, {"global"}, {}, s, 1));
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
