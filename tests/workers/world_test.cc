// End-to-end test of a world sweep (docs/campaigns.md "World sweeps"): a real
// `tomsweep run` of planner and bound jobs on loopback, DDS domains kWorld;
// the ledger and the report are checked afterwards.
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <set>

#include "coordinator/analysis/bounds.h"
#include "coordinator/analysis/ledger_records.h"
#include "coordinator/ledger/ledger.h"
#include "tests/workers/domains.h"
#include "tests/workers/e2e_util.h"

namespace tom {
namespace {

// This file's DDS domain ids (tests/workers/domains.h).
constexpr tom::test_domains::Range kDomains = tom::test_domains::kWorld;

using e2e::Process;

const std::string kWorldTiny = std::string(TOM_SOURCE_DIR) + "/tests/data/world_tiny.toml";

TEST(WorldSweep, ATinyWorldCampaignRunsPlannerAndBoundJobsAndReportsTheWorldTable) {
  const std::string dir = e2e::fresh_dir("world");
  Process run({"run", kWorldTiny, "--workers", "2", "--out", dir, "--domain", kDomains.arg(0),
               "--lease", "10"},
              dir + "/run.log");
  ASSERT_EQ(run.wait(240), 0) << run.log();
  auto ledger = coord::Ledger::open_existing(dir + "/ledger.sqlite");
  std::map<coord::JobKind, int> kinds;
  for (const auto& j : ledger->jobs()) {
    EXPECT_EQ(j.state, coord::JobState::kDone) << j.id;
    ++kinds[j.kind];
  }
  // Points: defaults, detection 0.8, window 2, window 5; 2 map sets each.
  EXPECT_EQ(kinds[coord::JobKind::kPlan], 4);
  EXPECT_EQ(kinds[coord::JobKind::kBound], 8);
  EXPECT_EQ(kinds[coord::JobKind::kTrain], 0);
  const auto results = ledger->results(coord::JobKind::kBound);
  ASSERT_EQ(results.size(), 8u);
  std::set<int> windows;
  for (const auto& r : results) {
    EXPECT_NO_THROW(coord::check_bound_payload(r.payload)) << r.payload.dump();
    EXPECT_EQ(r.payload.dump().find("null"), std::string::npos);
    ASSERT_EQ(r.payload["bounds"].size(), 2u);  // two placement seeds
    const auto& global = r.payload["bounds"][0]["conditions"]["global"];
    EXPECT_GT(global["samples"].get<int>(), 0);
    const double b = global["bound"].get<double>(), h = global["bound_history"].get<double>();
    EXPECT_GT(b, 0.25);  // better than chance among 4 objects
    // With detection 1, seeing more of the history can only help; with detection < 1 an
    // unseen target may have been in view, and the exclusion rule can then be wrong.
    if (!r.descriptor["point"].contains("detection")) {
      EXPECT_LE(b, h + 1e-12);
    }
    windows.insert(r.payload["bounds"][0]["window"].get<int>());
  }
  EXPECT_EQ(windows, (std::set<int>{2, 5}));
  const auto records = coord::bound_records(*ledger);
  EXPECT_EQ(records.size(), 16u);
  const auto rows = coord::build_world_table(records);
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_EQ(rows[0].label, "defaults");
  EXPECT_EQ(rows[0].map_sets, 2);
  EXPECT_TRUE(std::filesystem::exists(dir + "/report/world.csv"));
  EXPECT_TRUE(std::filesystem::exists(dir + "/report/index.html"));
  EXPECT_FALSE(std::filesystem::exists(dir + "/report/results.csv"));
  EXPECT_NE(run.log().find("World sweep: ideal-observer bound"), std::string::npos) << run.log();
  EXPECT_NE(run.log().find("| detection=0.8 "), std::string::npos);
}

TEST(WorldSweep, ACampaignAskingForNothingExitsWithCodeTwoAndItsLine) {
  const std::string dir = e2e::fresh_dir("world_bad");
  const std::string path = dir + "/nothing.toml";
  std::ofstream(path) << "name = \"x\"\n\n[grid]\ndetection = [0.8]\n";
  Process run({"run", path, "--out", dir + "/out", "--domain", kDomains.arg(1)}, dir + "/bad.log");
  EXPECT_EQ(run.wait(30), 2);
  EXPECT_NE(run.log().find(path + ":3: key 'grid': the campaign asks for neither training"),
            std::string::npos)
      << run.log();
  const std::string bad_bound = dir + "/bound.toml";
  std::ofstream(bad_bound) << "name = \"x\"\n[bound]\nwindow = [2]\nmaps = 3\n";
  Process run2({"run", bad_bound, "--out", dir + "/out2", "--domain", kDomains.arg(1)},
               dir + "/bad2.log");
  EXPECT_EQ(run2.wait(30), 2);
  EXPECT_NE(run2.log().find(bad_bound + ":4: key 'bound.maps': unknown key"), std::string::npos)
      << run2.log();
}

}  // namespace
}  // namespace tom
