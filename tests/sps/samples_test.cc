// The ideal-observer bound and the shared condition placement (SPEC §4), on
// hand-made trajectories whose answers are known.
#include "sps/samples.h"

#include <gtest/gtest.h>

#include <cstdlib>

#include "sim/base/error.h"
#include "tests/sps/fixture.h"

namespace tom::sps {
namespace {

using testing::bordered_map;
using testing::fill_observations;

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

}  // namespace
}  // namespace tom::sps
