// The readings of the paper's open points (docs/fidelity.md, "Readings") on
// hand-made trajectories: the fixed horizon, the a_t action plane and its
// labels, the sample sets, and the placement rules.
#include <gtest/gtest.h>

#include <algorithm>
#include <set>

#include "sim/base/error.h"
#include "sps/encoding.h"
#include "sps/placement.h"
#include "sps/samples.h"
#include "tests/sps/fixture.h"

namespace tom::sps {
namespace {

using testing::Walk;

TEST(Padding, AnEpisodeOnAFixedHorizonStaysOnTheTargetAndEveryStayIsAFinalSample) {
  Walk w;
  const sim::Trajectory p = w.padded(12);
  sim::Dataset d;
  d.maps = {w.map};
  d.trajectories = {p};
  std::vector<SampleRef> s;
  append_samples(d, 0, SampleOptions{}, 0, &s);
  ASSERT_EQ(s.size(), 13u);  // t = 0..12: the 7 steps of the search, 5 stays, the final step
  for (int t = 0; t <= 12; ++t) {
    const Phase ph = phase_of(p, t);
    EXPECT_EQ(ph == Phase::kFinal, t >= 7) << t;
    if (t >= 7) {
      EXPECT_EQ(action_label(p, t), sim::kStay) << t;
      EXPECT_EQ(position_label(p, t), p.target) << t;
    }
  }
  // Unpadded, only t = T stands on the target.
  for (int t = 0; t < w.tr.steps(); ++t) EXPECT_NE(phase_of(w.tr, t), Phase::kFinal) << t;
}

TEST(Padding, TheSimulatorRefusesAHorizonBelowTheStepCapAndPadsAReachedEpisode) {
  sim::EpisodeSettings e;
  e.step_cap = 15;
  e.pad_to = 14;
  try {
    sim::validate(e);
    FAIL() << "pad_to 14 below the step cap 15 was accepted";
  } catch (const InputError& err) {
    EXPECT_NE(std::string(err.what()).find("pad_to must be 0 or in step_cap"), std::string::npos)
        << err.what();
  }
  e.pad_to = 15;
  EXPECT_NO_THROW(sim::validate(e));
  e.pad_to = 0;
  EXPECT_NO_THROW(sim::validate(e));
  Walk w;
  sim::PlannerSettings planner;
  planner.simulations = 50;
  e.pad_to = 20;
  e.step_cap = 20;
  const sim::Trajectory t =
      sim::run_episode(w.map, w.view, planner, e, w.map.cell(1, 1), w.map.cell(1, 3), 7);
  ASSERT_TRUE(t.reached);
  EXPECT_EQ(t.steps(), 20);
  const int reach = static_cast<int>(
      std::find(t.positions.begin(), t.positions.end(), static_cast<int16_t>(t.target)) -
      t.positions.begin());
  for (int s = reach; s < t.steps(); ++s) {
    EXPECT_EQ(t.actions[static_cast<size_t>(s)], sim::kStay) << s;
    EXPECT_EQ(t.positions[static_cast<size_t>(s) + 1], t.target) << s;
  }
}

TEST(InputAction, TheCurrentReadingShowsTheActionTakenAtTAndLabelsTheNextPair) {
  Walk w;
  Objects o;
  o.cells = {w.map.cell(4, 1), w.tr.target, w.map.cell(5, 1), w.map.cell(1, 5)};
  const int n = w.map.cells();
  std::vector<float> prev(static_cast<size_t>(planes_for(kDefaultWindow) * n));
  std::vector<float> cur(prev.size());
  const int t = 3;
  encode(w.map, w.tr, t, o, kDefaultWindow, prev.data(), InputAction::kPrevious);
  encode(w.map, w.tr, t, o, kDefaultWindow, cur.data(), InputAction::kCurrent);
  const int a_prev = w.tr.actions[2], a_now = w.tr.actions[3];
  ASSERT_NE(a_prev, a_now == a_prev ? -1 : a_prev);
  EXPECT_EQ(w.at(prev, kActionPlane + a_prev, 0), 1.0f);
  EXPECT_EQ(w.at(cur, kActionPlane + a_now, 0), 1.0f);
  for (int a = 0; a < sim::kNumActions; ++a) {
    if (a != a_now) {
      EXPECT_EQ(w.at(cur, kActionPlane + a, 17), 0.0f) << a;
    }
  }
  // Every other plane is the same under both readings.
  for (size_t i = static_cast<size_t>(kObjectPlane * n); i < cur.size(); ++i)
    ASSERT_EQ(cur[i], prev[i]) << i;
  // At t = 0 the current reading has an action; at t = T it is "stay".
  encode(w.map, w.tr, 0, o, kDefaultWindow, cur.data(), InputAction::kCurrent);
  EXPECT_EQ(w.at(cur, kActionPlane + w.tr.actions[0], 5), 1.0f);
  encode(w.map, w.tr, w.tr.steps(), o, kDefaultWindow, cur.data(), InputAction::kCurrent);
  EXPECT_EQ(w.at(cur, kActionPlane + sim::kStay, 5), 1.0f);
  // Labels: a_{t+1} and p_{t+2}, "stay" and p_T past the end.
  EXPECT_EQ(action_label(w.tr, t, InputAction::kCurrent), w.tr.actions[4]);
  EXPECT_EQ(position_label(w.tr, t, InputAction::kCurrent), w.tr.positions[5]);
  EXPECT_EQ(action_label(w.tr, 6, InputAction::kCurrent), sim::kStay);
  EXPECT_EQ(position_label(w.tr, 6, InputAction::kCurrent), w.tr.target);
  EXPECT_EQ(action_label(w.tr, t), w.tr.actions[3]);  // SPEC's: a_t, p_{t+1}
  EXPECT_EQ(position_label(w.tr, t), w.tr.positions[4]);
}

TEST(SampleSets, FullWindowKeepsStepsWithFivePastStepsAndOnePerTrajectoryDrawsOneFixedStep) {
  Walk w;
  sim::Dataset d;
  d.maps = {w.map};
  d.trajectories = {w.tr, w.tr, w.tr};
  std::vector<SampleRef> s;
  SampleOptions full;
  full.sample_set = SampleSet::kFullWindow;
  append_samples(d, 0, full, 0, &s);
  ASSERT_EQ(s.size(), 9u);  // t = 5, 6, 7 of each
  for (const SampleRef& r : s) EXPECT_GE(r.t, kDefaultWindow);
  SampleOptions one;
  one.sample_set = SampleSet::kOnePerTrajectory;
  std::vector<SampleRef> a, b;
  append_samples(d, 0, one, 0, &a);
  append_samples(d, 0, one, 0, &b);
  ASSERT_EQ(a.size(), 3u);
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].traj, static_cast<int>(i));
    EXPECT_EQ(a[i].t, b[i].t);  // from the data alone: train, eval and bound agree
    EXPECT_GE(a[i].t, 0);
    EXPECT_LE(a[i].t, w.tr.steps());
  }
  // Over many trajectories the draw covers more than one step.
  d.trajectories.assign(40, w.tr);
  std::vector<SampleRef> many;
  append_samples(d, 0, one, 0, &many);
  std::set<int> steps;
  for (const SampleRef& r : many) steps.insert(r.t);
  EXPECT_GT(steps.size(), 3u);
}

TEST(Placement, SeenEmptyPutsDistractorsOnlyOnCellsInViewBySteptT) {
  Walk w;
  const Condition global = parse_condition("global");
  for (int t = 0; t <= w.tr.steps(); ++t) {
    const StepContext ctx = step_context(w.map, w.view, w.tr, t, kDefaultWindow);
    for (uint64_t seed = 0; seed < 20; ++seed) {
      sim::Rng rng(seed);
      Objects o;
      if (!place_objects(global, DistractorRule::kSeenEmpty, w.map, w.tr, t, ctx, rng, &o))
        continue;
      for (int cell : o.cells) {
        if (cell == w.tr.target) continue;
        EXPECT_TRUE(ctx.viewed[static_cast<size_t>(cell)]) << "t " << t << " cell " << cell;
        EXPECT_NE(cell, w.tr.positions[static_cast<size_t>(std::min(t, w.tr.steps()))]);
      }
    }
  }
  EXPECT_EQ(parse_distractor_rule("seen-empty"), DistractorRule::kSeenEmpty);
}

TEST(Placement, AnAbsentRestLeavesOnlyTheConditionsKDistractorsAndEmptyPlanes) {
  Walk w;
  const int t = 4;
  const StepContext ctx = step_context(w.map, w.view, w.tr, t, kDefaultWindow);
  for (int k = 1; k <= 3; ++k) {
    const Condition c = parse_condition("neglected-" + std::to_string(k) + "-unseen");
    sim::Rng rng(static_cast<uint64_t>(k));
    Objects o;
    ASSERT_TRUE(place_objects(c, DistractorRule::kAnyFree, w.map, w.tr, t, ctx, rng, &o,
                              RestRule::kAbsent));
    const int absent = static_cast<int>(std::count(o.cells.begin(), o.cells.end(), kAbsent));
    EXPECT_EQ(absent, kDistractors - k);
    EXPECT_EQ(std::count(o.cells.begin(), o.cells.end(), w.tr.target), 1);
    for (int cell : o.cells) {
      if (cell != kAbsent && cell != w.tr.target) {
        EXPECT_TRUE(ctx.window_stood[static_cast<size_t>(cell)]);
      }
    }
    std::vector<float> x(static_cast<size_t>(planes_for(kDefaultWindow) * w.map.cells()));
    encode(w.map, w.tr, t, o, kDefaultWindow, x.data());
    float objects = 0;
    for (int p = kObjectPlane; p < kObjectPlane + kObjects; ++p)
      for (int cell = 0; cell < w.map.cells(); ++cell) objects += w.at(x, p, cell);
    EXPECT_EQ(objects, static_cast<float>(k + 1));
    // The observers count only the objects present: one stood-on distractor
    // is ruled out, so the target is the one object left.
    EXPECT_DOUBLE_EQ(uniform_among(o, w.tr.target, [&](size_t i) { return !ctx.window_stood[i]; }),
                     1.0);
  }
  // Global keeps its three distractors under any rest reading.
  sim::Rng rng(9);
  Objects o;
  ASSERT_TRUE(place_objects(parse_condition("global"), DistractorRule::kAnyFree, w.map, w.tr, t,
                            ctx, rng, &o, RestRule::kAbsent));
  EXPECT_EQ(std::count(o.cells.begin(), o.cells.end(), kAbsent), 0);
}

TEST(Placement, ASeenEmptyRestPutsTheOtherDistractorsOnSeenCells) {
  Walk w;
  const int t = 4;
  const StepContext ctx = step_context(w.map, w.view, w.tr, t, kDefaultWindow);
  const Condition c = parse_condition("aligned-1-unseen");
  for (uint64_t seed = 0; seed < 30; ++seed) {
    sim::Rng rng(seed);
    Objects o;
    ASSERT_TRUE(place_objects(c, DistractorRule::kAnyFree, w.map, w.tr, t, ctx, rng, &o,
                              RestRule::kSeenEmpty));
    int future = 0;
    for (int cell : o.cells) {
      if (cell == w.tr.target) continue;
      const size_t i = static_cast<size_t>(cell);
      if (ctx.future[i]) {
        ++future;
      } else {
        EXPECT_TRUE(ctx.viewed[i]) << cell;
      }
    }
    EXPECT_EQ(future, 1);
  }
}

TEST(Visible, TheInViewReadingSplitsByTheViewAtTNotBySeenSoFar) {
  Walk w;
  const Condition seen = parse_condition("neglected-1-seen");
  for (int t = 0; t <= w.tr.steps(); ++t) {
    const bool ever = phase_of(w.tr, t) != Phase::kUnseen;
    const bool now =
        w.view.sees(w.tr.positions[static_cast<size_t>(std::min(t, w.tr.steps()))], w.tr.target);
    EXPECT_EQ(in_population(seen, w.tr, t), ever) << t;
    EXPECT_EQ(in_population(seen, w.tr, t, VisibleRule::kInView, &w.view), now) << t;
  }
  // The hidden condition is about the target not yet seen, whatever the reading.
  const Condition hidden = parse_condition("hidden");
  for (int t = 0; t <= w.tr.steps(); ++t)
    EXPECT_EQ(in_population(hidden, w.tr, t, VisibleRule::kInView, &w.view),
              phase_of(w.tr, t) == Phase::kUnseen);
}

TEST(Observers, WithATInTheInputTheCeilingReadsTheSighting) {
  Walk w;
  // The sighting step: the target first in view.
  int s = 0;
  while (phase_of(w.tr, s) != Phase::kSighting) ++s;
  const StepContext ctx = step_context(w.map, w.view, w.tr, s, kDefaultWindow);
  Objects o;
  o.cells = {w.tr.target, w.map.cell(1, 1), w.map.cell(1, 2),
             w.map.cell(2, 1)};  // all but the target seen before
  const double agnostic = agnostic_observer(Phase::kSighting, o, w.tr.target, ctx, true);
  const double told = action_observer(Phase::kSighting, o, w.tr.target, ctx, w.map, w.tr, s, true);
  EXPECT_DOUBLE_EQ(told, 1.0);
  EXPECT_LE(agnostic, told);
  // Before the sighting a_t tells that the target is not in view at t either.
  const StepContext c0 = step_context(w.map, w.view, w.tr, 0, kDefaultWindow);
  Objects u;
  u.cells = {w.tr.target, w.map.cell(1, 2), w.map.cell(2, 2), w.map.cell(1, 3)};
  EXPECT_DOUBLE_EQ(action_observer(Phase::kUnseen, u, w.tr.target, c0, w.map, w.tr, 0, true),
                   ideal_observer(Phase::kUnseen, u, w.tr.target, c0, true));
}

TEST(Readings, SettingsRefuseUnknownValuesNamingTheSettingAndLeaveSpecsReadingsOutOfJson) {
  TrainSettings s;
  const nlohmann::json j = s;
  for (const std::string& k : reading_keys()) EXPECT_FALSE(j.contains(k)) << k;
  EXPECT_TRUE(reading_values(s, 0).empty());
  TrainSettings t;
  from_json(nlohmann::json{{"input_action", "current"}, {"rest", "absent"}}, t);
  EXPECT_EQ(t.input_action, InputAction::kCurrent);
  EXPECT_EQ(t.rest, RestRule::kAbsent);
  EXPECT_EQ(reading_values(t, 15),
            (nlohmann::json{{"pad_to", 15}, {"input_action", "current"}, {"rest", "absent"}}));
  for (const char* k : {"input_action", "sample_set", "visible", "rest"}) {
    TrainSettings u;
    try {
      from_json(nlohmann::json{{k, "sideways"}}, u);
      FAIL() << k << " accepted an unknown value";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(k), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace tom::sps
