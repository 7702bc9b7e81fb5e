#include "coordinator/adaptive/simulate.h"

#include <gtest/gtest.h>

#include "sim/base/error.h"

namespace tom::coord {
namespace {

Campaign campaign(const std::string& adaptive) {
  return parse_campaign(
      "name = \"s\"\n[grid]\nmaps = [5]\nlr = [0.0001, 0.0003, 0.001, 0.003, 0.01, 0.03]\n"
      "seed = [1,2,3,4,5,6,7,8,9,10,11,12,13,14,15,16,17,18]\narch = [\"bel\", \"nobel\"]\n" +
          adaptive,
      "s.toml");
}

const char* kSeq = "[adaptive]\nseeds = \"sequential\"\nlooks = [6, 12, 18]\n";

TEST(AdaptiveSimulate, TheSequentialRuleKeepsTheTypeOneErrorOfTheFixedDesign) {
  const auto s = simulate_sequential(campaign(kSeq), {{"a", 5, 1.0}}, 0.0, 20000, 3);
  // 20,000 draws: a standard error of 0.0015 around 0.05.
  EXPECT_LT(s.reject_sequential, 0.05 + 0.0045);
  EXPECT_NEAR(s.reject_fixed, 0.05, 0.0045);
  EXPECT_LT(s.mean_seeds, 18);  // futility stops some groups early
}

TEST(AdaptiveSimulate, AnEffectOfOneSpreadIsFoundAlmostAsOftenAsByTheFixedDesignWithFewerSeeds) {
  const auto s = simulate_sequential(campaign(kSeq), {{"a", 5, 1.0}}, 1.0, 4000, 4);
  EXPECT_GT(s.reject_fixed, 0.97);  // the t-test at 18 seeds: 0.98
  // The price of stopping early: a few points of power (futility at 6 seeds).
  EXPECT_GT(s.reject_sequential, s.reject_fixed - 0.07);
  EXPECT_LT(s.mean_seeds, 14);
}

TEST(AdaptiveSimulate, TheSameSeedGivesTheSameNumbers) {
  const auto a = simulate_sequential(campaign(kSeq), {{"a", 5, 2.0}}, 0.5, 500, 9);
  const auto b = simulate_sequential(campaign(kSeq), {{"a", 5, 2.0}}, 0.5, 500, 9);
  EXPECT_EQ(a.reject_sequential, b.reject_sequential);
  EXPECT_EQ(a.mean_seeds, b.mean_seeds);
}

TEST(AdaptiveSimulate, HalvingKeepsAClearlyBestRateAndSpendsFewerRuns) {
  const Campaign c = campaign("[adaptive]\nlr = \"halving\"\n");
  const auto h = simulate_halving(c, {-3, -2, -1, 0, -1, -2}, 0.5, 4000, 5);
  EXPECT_GT(h.keep_best, 0.9);
  EXPECT_GT(h.keep_best_fixed, 0.99);
  // 6 x 3, 3 x 3 more, then 1: 18 + 9 = 27 runs to choose, against 6 x 18.
  EXPECT_NEAR(h.mean_runs, 27, 1e-9);
  EXPECT_NEAR(h.mean_final_seeds, 6, 1e-9);
}

TEST(AdaptiveSimulate, RulesTheCampaignLacksAreRefused) {
  EXPECT_THROW(
      simulate_sequential(campaign("[adaptive]\nlr = \"halving\"\n"), {{"a", 5, 1}}, 0, 100, 1),
      InputError);
  EXPECT_THROW(simulate_halving(campaign(kSeq), {0, 0, 0, 0, 0, 0}, 1, 100, 1), InputError);
  EXPECT_THROW(simulate_halving(campaign("[adaptive]\nlr = \"halving\"\n"), {0, 0}, 1, 100, 1),
               InputError);
}

}  // namespace
}  // namespace tom::coord
