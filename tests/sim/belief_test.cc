#include "sim/belief.h"

#include <gtest/gtest.h>

#include "sim/base/error.h"

namespace tom::sim {
namespace {

// 1x7 corridor inside a 3x9 frame: free cells (1,1)..(1,7).
Map corridor() {
  std::vector<uint8_t> w(27, 1);
  for (int c = 1; c <= 7; ++c) w[9 + c] = 0;
  return Map(9, 3, w);
}

TEST(Belief, PriorIsUniformOverFreeCellsOtherThanTheStart) {
  Map m = corridor();
  Belief b(m, m.cell(1, 1));
  EXPECT_DOUBLE_EQ(b[m.cell(1, 1)], 0.0);
  for (int c = 2; c <= 7; ++c) EXPECT_DOUBLE_EQ(b[m.cell(1, c)], 1.0 / 6);
  EXPECT_DOUBLE_EQ(b[0], 0.0);  // wall
}

TEST(Belief, NothingSeenWithPerfectDetectionZeroesTheViewedCells) {
  Map m = corridor();
  FieldOfView v(m, ViewSettings{1, false});
  Belief b(m, m.cell(1, 1));
  b.observe(v, m.cell(1, 1), kNothing, 1.0);
  // (1,2) is viewed and drops out; 5 cells remain.
  EXPECT_DOUBLE_EQ(b[m.cell(1, 2)], 0.0);
  for (int c = 3; c <= 7; ++c) EXPECT_DOUBLE_EQ(b[m.cell(1, c)], 0.2);
}

TEST(Belief, NothingSeenWithImperfectDetectionMatchesHandComputedPosterior) {
  Map m = corridor();
  FieldOfView v(m, ViewSettings{1, false});
  Belief b(m, m.cell(1, 1));
  // Standing on (1,4): view covers (1,3),(1,4),(1,5). d = 0.8.
  // Prior 1/6 on cells 2..7. Likelihood of "nothing": 0.2 on 3,4,5, else 1.
  // Unnormalised: 3 x 1/6 + 3 x 0.2/6 = 3.6/6. Posterior: 1/3.6 and 0.2/3.6.
  b.observe(v, m.cell(1, 4), kNothing, 0.8);
  EXPECT_NEAR(b[m.cell(1, 2)], 1.0 / 3.6, 1e-12);
  EXPECT_NEAR(b[m.cell(1, 4)], 0.2 / 3.6, 1e-12);
  EXPECT_NEAR(b[m.cell(1, 7)], 1.0 / 3.6, 1e-12);
  // A second miss from the same place: 0.04 vs 1 -> 0.04/3.12 and 1/3.12.
  b.observe(v, m.cell(1, 4), kNothing, 0.8);
  EXPECT_NEAR(b[m.cell(1, 4)], 0.04 / 3.12, 1e-12);
  EXPECT_NEAR(b[m.cell(1, 6)], 1.0 / 3.12, 1e-12);
  EXPECT_NEAR(b.probabilities().sum(), 1.0, 1e-12);
}

TEST(Belief, SeenTargetBecomesAPointMass) {
  Map m = corridor();
  FieldOfView v(m, ViewSettings{1, false});
  Belief b(m, m.cell(1, 1));
  b.observe(v, m.cell(1, 4), m.cell(1, 5), 0.7);
  EXPECT_DOUBLE_EQ(b[m.cell(1, 5)], 1.0);
  EXPECT_DOUBLE_EQ(b.entropy(), 0.0);
}

TEST(Belief, ImpossibleObservationsAreRefused) {
  Map m = corridor();
  FieldOfView v(m, ViewSettings{1, false});
  Belief b(m, m.cell(1, 1));
  EXPECT_THROW(b.observe(v, m.cell(1, 4), m.cell(1, 7), 1.0), InputError);  // out of view
  EXPECT_THROW(b.observe(v, m.cell(1, 2), m.cell(1, 1), 1.0), InputError);  // zero prior
}

TEST(Belief, EntropyOfTheUniformPriorIsLogOfTheSupport) {
  Map m = corridor();
  Belief b(m, m.cell(1, 1));
  EXPECT_NEAR(b.entropy(), std::log2(6.0), 1e-12);
}

TEST(Belief, SamplingFollowsTheProbabilities) {
  Map m = corridor();
  FieldOfView v(m, ViewSettings{1, false});
  Belief b(m, m.cell(1, 1));
  b.observe(v, m.cell(1, 4), kNothing, 0.8);
  Rng rng(5);
  std::vector<int> counts(static_cast<size_t>(m.cells()), 0);
  const int n = 200000;
  for (int i = 0; i < n; ++i) ++counts[static_cast<size_t>(b.sample(rng))];
  for (int c = 0; c < m.cells(); ++c)
    EXPECT_NEAR(counts[static_cast<size_t>(c)] / double(n), b[c], 0.005);
}

}  // namespace
}  // namespace tom::sim
