// Reference values: computed with mpmath 1.3 at 30 digits (the regularised incomplete
// beta, p = I_{df/(df+t^2)}(df/2, 1/2)), and where the degrees of freedom are 2 also by
// hand with the closed form p = 1 - |t| / sqrt(2 + t^2). The script is quoted in
// docs/analysis.md ("Checking the statistics").
#include "coordinator/analysis/stats.h"

#include <cmath>

#include <gtest/gtest.h>

namespace tom::coord {
namespace {

TEST(Stats, MeanAndSampleVarianceMatchHandValues) {
  const std::vector<double> a = {41.2, 43.5, 39.8, 44.1, 42.0};
  EXPECT_NEAR(mean(a), 42.12, 1e-12);
  ASSERT_TRUE(sample_variance(a).has_value());
  EXPECT_NEAR(*sample_variance(a), 3.017, 1e-12);  // sum of squares 12.068 / 4
  const Summary s = summarize({38.9, 40.2, 37.5, 41.0});
  EXPECT_EQ(s.n, 4);
  EXPECT_NEAR(s.mean, 39.4, 1e-12);
  EXPECT_NEAR(*s.variance, 2.353333333333333, 1e-12);  // 7.06 / 3
}

TEST(Stats, OneValueHasAMeanButNoVariance) {
  const Summary s = summarize({37.5});
  EXPECT_EQ(s.n, 1);
  EXPECT_DOUBLE_EQ(s.mean, 37.5);
  EXPECT_FALSE(s.variance.has_value());
  EXPECT_EQ(summarize({}).n, 0);
  EXPECT_THROW(mean({}), std::invalid_argument);
}

TEST(Stats, IdenticalValuesGiveExactlyZeroVariance) {
  // 0.1 + 0.1 + 0.1 != 0.3 in binary: the mean must still be the common value.
  const std::vector<double> v = {30.000000000000004, 30.000000000000004, 30.000000000000004};
  EXPECT_EQ(mean(v), v[0]);
  EXPECT_EQ(*sample_variance(v), 0.0);
}

TEST(Stats, WelchTestMatchesReferenceForUnequalVariances) {
  const TestResult r = welch_t_test({41.2, 43.5, 39.8, 44.1, 42.0}, {38.9, 40.2, 37.5, 41.0});
  ASSERT_TRUE(r.p && r.t && r.df);
  EXPECT_NEAR(*r.t, 2.49160595723723329, 1e-10);
  EXPECT_NEAR(*r.df, 6.88089811853179030, 1e-9);
  EXPECT_NEAR(*r.p, 0.0420697139413596262, 1e-10);
  EXPECT_FALSE(r.degenerate);
  EXPECT_TRUE(r.note.empty());
}

TEST(Stats, WelchTestWithEqualVariancesHasPooledDegreesOfFreedom) {
  // Equal sizes and variances: Welch–Satterthwaite gives n1 + n2 - 2 = 8, t = -2.
  const TestResult r = welch_t_test({1, 2, 3, 4, 5}, {3, 4, 5, 6, 7});
  ASSERT_TRUE(r.p);
  EXPECT_NEAR(*r.t, -2.0, 1e-12);
  EXPECT_NEAR(*r.df, 8.0, 1e-12);
  EXPECT_NEAR(*r.p, 0.0805162379572626713, 1e-10);
}

TEST(Stats, WelchTestWithTwoSeedsEachMatchesTheClosedForm) {
  // t = -3/sqrt(2), df = 2, so p = 1 - sqrt(4.5 / 6.5) = 1 - sqrt(9/13).
  const TestResult r = welch_t_test({0, 2}, {3, 5});
  ASSERT_TRUE(r.p);
  EXPECT_NEAR(*r.df, 2.0, 1e-12);
  EXPECT_NEAR(*r.p, 1.0 - std::sqrt(9.0 / 13.0), 1e-12);
  EXPECT_NEAR(*r.p, 0.167949705662156317, 1e-12);
}

TEST(Stats, PValueIsSymmetricInTheOrderOfTheGroups) {
  const TestResult ab = welch_t_test({41.2, 43.5, 39.8}, {38.9, 40.2, 37.5, 41.0});
  const TestResult ba = welch_t_test({38.9, 40.2, 37.5, 41.0}, {41.2, 43.5, 39.8});
  EXPECT_DOUBLE_EQ(*ab.p, *ba.p);
  EXPECT_DOUBLE_EQ(*ab.t, -*ba.t);
}

TEST(Stats, OneSeedInAGroupLeavesThePValueUndefined) {
  const TestResult r = welch_t_test({40.0}, {38.0, 39.0, 41.0});
  EXPECT_FALSE(r.p.has_value());
  EXPECT_FALSE(r.t.has_value());
  EXPECT_FALSE(r.degenerate);
  EXPECT_EQ(r.note, "fewer than 2 seeds");
  EXPECT_FALSE(welch_t_test({}, {}).p.has_value());
}

TEST(Stats, OneZeroVarianceGroupStillGivesAWelchTest) {
  // All variance comes from b, so df = n_b - 1 = 3.
  const TestResult r = welch_t_test({30, 30, 30}, {28, 31, 29, 33});
  ASSERT_TRUE(r.p);
  EXPECT_NEAR(*r.df, 3.0, 1e-12);
  EXPECT_NEAR(*r.t, -0.225493808400848656, 1e-12);
  EXPECT_NEAR(*r.p, 0.836083225807962671, 1e-10);
}

TEST(Stats, IdenticalSamplesInBothGroupsGivePOneWithoutNaN) {
  const TestResult r = welch_t_test({35.5, 35.5, 35.5}, {35.5, 35.5});
  ASSERT_TRUE(r.p);
  EXPECT_EQ(*r.p, 1.0);
  EXPECT_TRUE(r.degenerate);
  EXPECT_FALSE(r.t.has_value());
  EXPECT_EQ(r.note, "zero variance");
}

TEST(Stats, ZeroVarianceGroupsWithDifferentMeansGivePZero) {
  const TestResult r = welch_t_test({40, 40, 40}, {30, 30, 30});
  ASSERT_TRUE(r.p);
  EXPECT_EQ(*r.p, 0.0);
  EXPECT_TRUE(r.degenerate);
}

TEST(Stats, PairedTestWithThreePairsMatchesTheClosedForm) {
  // Differences 1, 2, 3: mean 2, s.d. 1, t = 2 sqrt(3), df 2, p = 1 - sqrt(12/14).
  const TestResult r = paired_t_test({{3, 2}, {5, 3}, {7, 4}});
  ASSERT_TRUE(r.p);
  EXPECT_NEAR(*r.t, 2.0 * std::sqrt(3.0), 1e-12);
  EXPECT_NEAR(*r.df, 2.0, 0);
  EXPECT_NEAR(*r.p, 1.0 - std::sqrt(6.0 / 7.0), 1e-12);
}

TEST(Stats, PairingBySeedFindsADifferenceWelchMisses) {
  const std::vector<double> bel = {52.1, 48.3, 50.7, 49.9, 51.2, 47.8};
  const std::vector<double> nobel = {50.2, 47.9, 48.1, 49.5, 49.0, 47.1};
  std::vector<std::pair<double, double>> pairs;
  for (size_t i = 0; i < bel.size(); ++i) pairs.emplace_back(bel[i], nobel[i]);
  const TestResult paired = paired_t_test(pairs);
  const TestResult welch = welch_t_test(bel, nobel);
  EXPECT_NEAR(*paired.t, 3.41193115965534853, 1e-10);
  EXPECT_NEAR(*paired.p, 0.0190035355378646881, 1e-10);
  EXPECT_NEAR(*welch.df, 8.81051926723794366, 1e-9);
  EXPECT_NEAR(*welch.p, 0.134164553066348504, 1e-10);
}

TEST(Stats, PairedTestOfIdenticalDifferencesIsDegenerate) {
  const TestResult same = paired_t_test({{40, 38}, {41, 39}, {42, 40}});
  EXPECT_TRUE(same.degenerate);
  EXPECT_EQ(*same.p, 0.0);
  const TestResult none = paired_t_test({{40, 40}, {41, 41}});
  EXPECT_EQ(*none.p, 1.0);
  EXPECT_FALSE(paired_t_test({{40, 38}}).p.has_value());
}

}  // namespace
}  // namespace tom::coord
