#include "coordinator/campaign/adaptive_spec.h"

#include <gtest/gtest.h>

#include "coordinator/campaign/campaign.h"
#include "sim/base/error.h"

namespace tom::coord {
namespace {

std::string grid(const std::string& lr = "[0.0005, 0.001, 0.002]",
                 const std::string& arch = "[\"bel\", \"nobel\"]") {
  return "name = \"a\"\n[grid]\nmaps = [5, 25]\nlr = " + lr +
         "\nseed = [1, 2, 3, 4, 5, 6, 7, 8, 9]\narch = " + arch + "\n";
}

// The message parse_campaign throws for `text`, or "" if it parses.
std::string error_of(const std::string& text) {
  try {
    parse_campaign(text, "c.toml");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(AdaptiveSpec, HalvingAndSequentialSeedsParseWithTheirDefaults) {
  const Campaign c =
      parse_campaign(grid() + "[adaptive]\nlr = \"halving\"\nseeds = \"sequential\"\n", "c.toml");
  EXPECT_TRUE(c.adaptive.present);
  EXPECT_TRUE(c.adaptive.halving);
  EXPECT_TRUE(c.adaptive.sequential);
  EXPECT_EQ(c.adaptive.rung_seeds, 3);
  EXPECT_EQ(c.adaptive.looks, (std::vector<int>{3, 6, 9}));
  EXPECT_EQ(c.adaptive.spending, "obrien-fleming");
}

TEST(AdaptiveSpec, TheSpecCarriesTheTableOnlyWhenTheFileHasOne) {
  const Campaign plain = parse_campaign(grid(), "c.toml");
  EXPECT_FALSE(plain.canonical().contains("adaptive"));
  const Campaign a = parse_campaign(
      grid() + "[adaptive]\nseeds = \"sequential\"\nlooks = [4, 9]\nspending = \"pocock\"\n",
      "c.toml");
  ASSERT_TRUE(a.canonical().contains("adaptive"));
  const Campaign back = campaign_from_spec(a.canonical());
  EXPECT_EQ(back.hash(), a.hash());
  EXPECT_EQ(back.adaptive.looks, (std::vector<int>{4, 9}));
  EXPECT_EQ(back.adaptive.spending, "pocock");
  EXPECT_NE(a.hash(), plain.hash());
}

TEST(AdaptiveSpec, OneRateToHalveIsRefusedAtItsLine) {
  const std::string e = error_of(grid("[0.001]") + "[adaptive]\nlr = \"halving\"\n");
  EXPECT_NE(e.find("c.toml:8: key 'adaptive.lr': halving needs at least two rates"),
            std::string::npos)
      << e;
}

TEST(AdaptiveSpec, ALookAboveTheMaximumIsRefusedAtItsLine) {
  const std::string e =
      error_of(grid() + "[adaptive]\nseeds = \"sequential\"\nlooks = [3, 6, 12]\n");
  EXPECT_NE(e.find("c.toml:9: key 'adaptive.looks': look 12 is above the maximum, the 9 seeds"),
            std::string::npos)
      << e;
}

TEST(AdaptiveSpec, LooksThatDoNotEndAtTheMaximumOrDoNotRiseAreRefused) {
  EXPECT_NE(error_of(grid() + "[adaptive]\nseeds = \"sequential\"\nlooks = [3, 6]\n")
                .find("the last look must be the maximum, the 9 seeds"),
            std::string::npos);
  EXPECT_NE(error_of(grid() + "[adaptive]\nseeds = \"sequential\"\nlooks = [6, 3, 9]\n")
                .find("strictly ascending"),
            std::string::npos);
  EXPECT_NE(error_of(grid() + "[adaptive]\nseeds = \"sequential\"\nlooks = [1, 9]\n")
                .find("at least 2 seeds"),
            std::string::npos);
  EXPECT_NE(error_of(grid() + "[adaptive]\nlooks = [3, 9]\n").find("looks need seeds"),
            std::string::npos);
}

TEST(AdaptiveSpec, AnAlphaOutsideZeroToOneIsRefusedAtItsLine) {
  for (const char* alpha : {"0.0", "1.0", "-0.1", "1.5"}) {
    const std::string e = error_of(grid() + "[analysis]\nalpha = " + alpha +
                                   "\n[adaptive]\nseeds = \"sequential\"\n");
    EXPECT_NE(e.find("c.toml:8: key 'analysis.alpha'"), std::string::npos) << alpha << ": " << e;
  }
}

TEST(AdaptiveSpec, SequentialSeedsWithoutABelNobelPairAreRefused) {
  const std::string e =
      error_of(grid("[0.001]", "[\"bel\"]") + "[adaptive]\nseeds = \"sequential\"\n");
  EXPECT_NE(e.find("c.toml:7: key 'adaptive.seeds': sequential seeds test BEL - NoBEL cells"),
            std::string::npos)
      << e;
}

TEST(AdaptiveSpec, UnknownKeysValuesAndTypesAreRefusedNamingTheKey) {
  EXPECT_NE(error_of(grid() + "[adaptive]\nlr = \"asha\"\n")
                .find("key 'adaptive.lr': 'asha' is not one of halving, fixed"),
            std::string::npos);
  EXPECT_NE(error_of(grid() + "[adaptive]\nrungs = 3\n").find("key 'adaptive.rungs': unknown key"),
            std::string::npos);
  EXPECT_NE(error_of(grid() + "[adaptive]\nlr = \"halving\"\nrung_seeds = 1\n")
                .find("key 'adaptive.rung_seeds': must be in [2, 9]"),
            std::string::npos);
  EXPECT_NE(error_of(grid() + "[adaptive]\nseeds = \"sequential\"\nfutility = 1.5\n")
                .find("key 'adaptive.futility'"),
            std::string::npos);
  EXPECT_NE(error_of(grid() + "[adaptive]\nseeds = \"sequential\"\ntables = [\"globl\"]\n")
                .find("'globl' is not one of global"),
            std::string::npos);
  EXPECT_NE(error_of("adaptive = 3\n" + grid()).find("key 'adaptive': expected a table"),
            std::string::npos);
}

TEST(AdaptiveSpec, AWorldSweepHasNothingToAdapt) {
  const std::string e =
      error_of("name = \"w\"\n[bound]\nwindow = [5]\n[adaptive]\nlr = \"fixed\"\n");
  EXPECT_NE(e.find("a world sweep trains nothing to adapt"), std::string::npos) << e;
}

}  // namespace
}  // namespace tom::coord
