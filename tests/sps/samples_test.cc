// Which steps become samples, their labels and phases (SPEC §4).
#include "sps/samples.h"

#include <gtest/gtest.h>

#include "sim/base/error.h"
#include "tests/sps/fixture.h"

namespace tom::sps {
namespace {

using testing::bordered_map;
using testing::fill_observations;
using testing::Walk;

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

}  // namespace
}  // namespace tom::sps
