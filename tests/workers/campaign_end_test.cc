// A coordinator ends promptly once its campaign is done, whatever its peers
// do: a frozen (SIGSTOPped) worker that never acknowledges again cannot hold
// it past kCampaignEndGrace (workers/nodes/coordinator_node.h). DDS domains
// kCampaignEnd.
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "coordinator/ledger/ledger.h"
#include "tests/workers/domains.h"
#include "tests/workers/e2e_util.h"
#include "workers/nodes/coordinator_node.h"

namespace tom {
namespace {

constexpr tom::test_domains::Range kDomains = tom::test_domains::kCampaignEnd;
using Clock = std::chrono::steady_clock;

bool all_done(const std::string& db) {
  try {
    const coord::LedgerCounts c = coord::Ledger::open_existing(db)->counts();
    return c.total > 0 && c.by_state.at(coord::JobState::kDone) == c.total;
  } catch (const std::exception&) {
    return false;  // not created yet, or busy
  }
}

// The ids of the campaign's trainer jobs (`tomsweep jobs --json`).
std::vector<std::string> trainer_ids(const std::string& campaign) {
  std::string out;
  EXPECT_EQ(e2e::sh(e2e::kTomsweep + " jobs --json " + campaign, &out), 0) << out;
  std::vector<std::string> ids;
  std::istringstream lines(out);
  for (std::string line; std::getline(lines, line);) {
    const nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
    if (j.is_object() && j.value("kind", "") == "train") ids.push_back(j.at("id"));
  }
  return ids;
}

// Also: a worker that sees a job done elsewhere drops its checkpoint of it
// (here a planner-only worker holding a stale checkpoint of every trainer).
TEST(CampaignEnd, ACoordinatorExitsPromptlyAfterTheEndThoughAWorkerIsFrozen) {
  const std::string dir = e2e::fresh_dir("campaign_end");
  const std::string db = dir + "/ledger.sqlite";
  const std::vector<std::string> trainers = trainer_ids(e2e::kTiny);
  ASSERT_FALSE(trainers.empty());
  for (const std::string& id : trainers) {
    std::filesystem::create_directories(dir + "/plan-cache/checkpoints/" + id);
    std::ofstream(dir + "/plan-cache/checkpoints/" + id + "/checkpoint.pt") << "stale";
  }
  e2e::Process coord(e2e::coordinator_args(db, kDomains.arg(0)), dir + "/coord.log");
  e2e::Process frozen(e2e::worker_args(kDomains.arg(0), dir + "/frozen-cache"),
                      dir + "/frozen.log");
  ASSERT_TRUE(e2e::eventually(60, [&] {
    return frozen.log().find("following coordinator") != std::string::npos;
  })) << frozen.log();
  ::kill(frozen.pid(), SIGSTOP);  // matched, then silent: it acknowledges nothing more
  e2e::Process healthy(e2e::worker_args(kDomains.arg(0), dir + "/cache"), dir + "/healthy.log");
  std::vector<std::string> plan_only = e2e::worker_args(kDomains.arg(0), dir + "/plan-cache");
  plan_only.insert(plan_only.end(), {"--roles", "plan"});
  e2e::Process planner(plan_only, dir + "/planner.log");
  ASSERT_TRUE(e2e::eventually(300, [&] { return all_done(db); })) << coord.log();
  const auto done = Clock::now();
  const int code = coord.wait(60);
  const double took = std::chrono::duration<double>(Clock::now() - done).count();
  EXPECT_EQ(code, 0) << coord.log();
  // The end is seen within a second (the once-a-second check), then the bound.
  EXPECT_LE(took, std::chrono::duration<double>(workers::kCampaignEndGrace).count() + 2.0)
      << coord.log();
  for (const std::string& id : trainers)
    EXPECT_TRUE(e2e::eventually(
        10, [&] { return !std::filesystem::exists(dir + "/plan-cache/checkpoints/" + id); }))
        << id << "\n"
        << planner.log();
  EXPECT_NE(planner.log().find("is done; its checkpoint"), std::string::npos) << planner.log();
}

}  // namespace
}  // namespace tom
