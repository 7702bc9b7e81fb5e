#include "coordinator/adaptive/sequential.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace tom::coord {
namespace {

const std::vector<double> kThirds = {1.0 / 3, 2.0 / 3, 1.0};

TEST(Sequential, TheFirstOBrienFlemingBoundaryIsTheSpendingFunctionsOwnQuantile) {
  // alpha(t) = 2 - 2 Phi(z / sqrt(t)), so the first look's boundary is
  // z_{0.975} / sqrt(1/3) exactly; the later ones lie near the classic
  // O'Brien-Fleming shape (2.45, 2.00) and decrease.
  const Boundaries b = group_sequential_bounds(Spending::kOBrienFleming, 0.05, kThirds);
  ASSERT_EQ(b.z.size(), 3u);
  EXPECT_NEAR(b.z[0], 1.959964 * std::sqrt(3.0), 1e-4);
  EXPECT_NEAR(b.z[1], 2.45, 0.06);
  EXPECT_NEAR(b.z[2], 2.00, 0.03);
  EXPECT_GT(b.z[0], b.z[1]);
  EXPECT_GT(b.z[1], b.z[2]);
  EXPECT_NEAR(b.spent.back(), 0.05, 1e-6);
}

TEST(Sequential, ASingleLookIsTheFixedTwoSidedTest) {
  const Boundaries b = group_sequential_bounds(Spending::kPocock, 0.05, {1.0});
  EXPECT_NEAR(b.z[0], 1.95996, 1e-4);
  EXPECT_NEAR(stagewise_p(b, 0, 1.95996), 0.05, 1e-4);
}

// Brownian paths observed at the looks: the share that crosses each boundary
// first is the alpha the design says it spends there.
void expect_monte_carlo_alpha(Spending s, const std::vector<double>& t) {
  const Boundaries b = group_sequential_bounds(s, 0.05, t);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n01;
  const int n = 400000;
  std::vector<int> first(t.size(), 0);
  for (int i = 0; i < n; ++i) {
    double s_k = 0, t_prev = 0;
    for (size_t k = 0; k < t.size(); ++k) {
      s_k += std::sqrt(t[k] - t_prev) * n01(rng);
      t_prev = t[k];
      if (std::abs(s_k / std::sqrt(t[k])) >= b.z[k]) {
        ++first[k];
        break;
      }
    }
  }
  double cum = 0;
  for (size_t k = 0; k < t.size(); ++k) {
    cum += static_cast<double>(first[k]) / n;
    EXPECT_NEAR(cum, b.spent[k], 0.0015) << "look " << k;
    EXPECT_NEAR(b.spent[k], alpha_spent(s, 0.05, t[k]), 1e-6) << "look " << k;
  }
}

TEST(Sequential, TheOBrienFlemingDesignSpendsWhatMonteCarloPathsCross) {
  expect_monte_carlo_alpha(Spending::kOBrienFleming, kThirds);
}

TEST(Sequential, ThePocockDesignWithUnequalLooksSpendsWhatMonteCarloPathsCross) {
  expect_monte_carlo_alpha(Spending::kPocock, {0.25, 0.5, 0.75, 1.0});
}

TEST(Sequential, PocockSpendsMoreEarlyThanOBrienFleming) {
  const Boundaries p = group_sequential_bounds(Spending::kPocock, 0.05, kThirds);
  const Boundaries o = group_sequential_bounds(Spending::kOBrienFleming, 0.05, kThirds);
  EXPECT_LT(p.z[0], o.z[0]);
  EXPECT_GT(p.z[2], o.z[2]);
}

TEST(Sequential, TheAdjustedPOfAStopAtItsBoundaryIsTheAlphaSpentThrough) {
  const Boundaries b = group_sequential_bounds(Spending::kOBrienFleming, 0.05, kThirds);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(stagewise_p(b, k, b.z[k]), b.spent[k], 1e-6);
  // A later stop with a larger z is still less significant than any earlier stop.
  EXPECT_GT(stagewise_p(b, 1, 5.0), b.spent[0]);
  EXPECT_LT(stagewise_p(b, 2, 3.0), stagewise_p(b, 2, 2.1));
}

TEST(Sequential, ConditionalPowerRisesWithTheTrendAndIsExactAtTheLastLook) {
  const Boundaries b = group_sequential_bounds(Spending::kOBrienFleming, 0.05, kThirds);
  EXPECT_LT(conditional_power(b, 0, 0.2), 0.05);
  EXPECT_GT(conditional_power(b, 0, 2.5), 0.8);
  EXPECT_LT(conditional_power(b, 0, 1.0), conditional_power(b, 1, 2.0));
  EXPECT_EQ(conditional_power(b, 2, 2.1), 1.0);
  EXPECT_EQ(conditional_power(b, 2, 1.9), 0.0);
}

TEST(Sequential, ZOfATwoSidedPIsTheNormalQuantile) {
  EXPECT_NEAR(z_of_two_sided_p(0.05), 1.95996, 1e-4);
  EXPECT_EQ(z_of_two_sided_p(1.0), 0.0);
  EXPECT_TRUE(std::isinf(z_of_two_sided_p(0.0)));
}

TEST(Sequential, BadDesignsAreRefused) {
  EXPECT_THROW(group_sequential_bounds(Spending::kPocock, 0.05, {0.5, 0.9}), std::invalid_argument);
  EXPECT_THROW(group_sequential_bounds(Spending::kPocock, 0.05, {0.6, 0.5, 1}),
               std::invalid_argument);
  EXPECT_THROW(group_sequential_bounds(Spending::kPocock, 1.0, {1}), std::invalid_argument);
  EXPECT_THROW(parse_spending("haybittle"), std::exception);
}

}  // namespace
}  // namespace tom::coord
