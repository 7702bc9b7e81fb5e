// End-to-end tests of adaptive campaigns (tests/data/adaptive_tiny.toml: 2
// rates halved from 2 seeds, looks at 2 and 4 seeds, never futile): the
// coordinator adds the jobs the results call for, a coordinator killed in the
// middle and started again makes the same decisions, and replay, simulate
// and the report read what the run wrote.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "coordinator/ledger/ledger.h"
#include "tests/workers/domains.h"
#include "tests/workers/e2e_util.h"

namespace tom {
namespace {

constexpr tom::test_domains::Range kDomains = tom::test_domains::kAdaptive;
using e2e::eventually;
using e2e::Process;
using e2e::worker_args;

const std::string kAdaptiveTiny = std::string(TOM_SOURCE_DIR) + "/tests/data/adaptive_tiny.toml";

int ledger_jobs(const std::string& db) {
  if (!std::filesystem::exists(db)) return 0;
  try {
    return static_cast<int>(coord::Ledger::open_existing(db)->jobs().size());
  } catch (const std::exception&) {
    return 0;
  }
}

nlohmann::json status_json(const std::string& db) {
  std::string out;
  EXPECT_EQ(e2e::sh(e2e::kTomsweep + " status --json --db " + db, &out), 0) << out;
  return nlohmann::json::parse(out, nullptr, false);
}

// An uninterrupted `tomsweep run` of the campaign on DDS domain kDomains[i],
// into a fresh folder; returns its output folder. (ctest runs every test in
// its own process, side by side: each run takes its own domain.)
std::string uninterrupted_run(uint32_t i, const std::string& name) {
  const std::string d = e2e::fresh_dir(name);
  std::string out;
  const int rc = e2e::sh(e2e::kTomsweep + " run " + kAdaptiveTiny + " --workers 2 --domain " +
                             kDomains.arg(i) + " --out " + d + "/run",
                         &out);
  EXPECT_EQ(rc, 0) << out;
  return d + "/run";
}

TEST(Adaptive, TheCoordinatorAddsTheJobsTheResultsCallForAndReplayAndSimulateReadItsLedger) {
  const std::string run = uninterrupted_run(0, "adaptive_run");
  const std::string db = run + "/ledger.sqlite";
  const nlohmann::json s = status_json(db);
  ASSERT_TRUE(s.contains("adaptive")) << s.dump();
  // Rung 1: 2 rates x 2 seeds per arch (8); then the chosen rate's seeds 3, 4 (4).
  EXPECT_EQ(s["adaptive"]["trainer_wanted"], 12);
  EXPECT_EQ(s["adaptive"]["trainer_jobs"], 16);
  EXPECT_TRUE(s["adaptive"]["complete"]);
  EXPECT_EQ(s["jobs"], 2 + 12);  // 2 planner jobs
  EXPECT_EQ(s["states"]["done"], 14);
  EXPECT_EQ(s["states"]["failed"], 0);
  const std::string text = e2e::slurp(run + "/report/tables.md");
  EXPECT_NE(text.find("## Adaptive plan"), std::string::npos);
  EXPECT_NE(text.find("look 2 done"), std::string::npos) << text;
  EXPECT_FALSE(e2e::slurp(run + "/report/adaptive.csv").empty());

  // Replay needs every run of the full grid: this ledger lacks 4.
  std::string out;
  EXPECT_EQ(e2e::sh(e2e::kTomsweep + " replay " + kAdaptiveTiny + " --ledger " + db, &out), 2)
      << out;
  EXPECT_NE(out.find("the ledgers lack 4 run(s) of the full grid"), std::string::npos) << out;
  // The tiny runs' bel and nobel agree exactly, so no cell has a spread: --sd serves.
  ASSERT_EQ(e2e::sh(e2e::kTomsweep + " simulate " + kAdaptiveTiny + " --campaigns 200 --ledger " +
                        db + " --sd 1 --val-sd 1",
                    &out),
            0)
      << out;
  EXPECT_NE(out.find("## Sequential seeds"), std::string::npos) << out;
  EXPECT_NE(out.find("## Learning-rate halving"), std::string::npos) << out;
}

TEST(Adaptive, ACoordinatorKilledInTheMiddleResumesToTheSameDecisions) {
  const std::string dir = e2e::fresh_dir("adaptive_kill");
  const std::string db = dir + "/ledger.sqlite";
  const std::string uninterrupted = uninterrupted_run(1, "adaptive_whole");
  const auto cargs = e2e::coordinator_args(db, kDomains.arg(2), kAdaptiveTiny, "6");
  auto coord = std::make_unique<Process>(cargs, dir + "/coord1.log");
  Process a(worker_args(kDomains.arg(2), dir + "/cache-a"), dir + "/a.log");
  Process b(worker_args(kDomains.arg(2), dir + "/cache-b"), dir + "/b.log");
  // Killed once the plan has grown past its first rung (10 jobs).
  ASSERT_TRUE(eventually(180, [&] { return ledger_jobs(db) > 10; })) << coord->log();
  coord->kill9();
  Process coord2(cargs, dir + "/coord2.log");
  // The text monitor shows the plan's lines under the campaign.
  std::string view;
  EXPECT_EQ(e2e::sh(e2e::kTomsweep + " monitor --once --seconds 4 --dds-config local --domain " +
                        kDomains.arg(2),
                    &view),
            0)
      << view;
  EXPECT_NE(view.find("  adaptive: "), std::string::npos) << view;
  EXPECT_NE(view.find("trainer runs of the full grid"), std::string::npos) << view;
  ASSERT_EQ(coord2.wait(240), 0) << coord2.log();
  EXPECT_NE(coord2.log().find("resuming"), std::string::npos);
  const nlohmann::json s = status_json(db);
  const nlohmann::json u = status_json(uninterrupted + "/ledger.sqlite");
  EXPECT_EQ(s["adaptive"], u["adaptive"]);
  EXPECT_EQ(s["jobs"], u["jobs"]);
  std::string out;
  ASSERT_EQ(e2e::sh(e2e::kTomsweep + " report --db " + db + " --out " + dir + "/report", &out), 0)
      << out;
  EXPECT_EQ(e2e::slurp(dir + "/report/adaptive.csv"),
            e2e::slurp(uninterrupted + "/report/adaptive.csv"));
  EXPECT_EQ(e2e::slurp(dir + "/report/tables.csv"),
            e2e::slurp(uninterrupted + "/report/tables.csv"));
}

TEST(Adaptive, ReplayAndSimulateOfACampaignWithoutAnAdaptiveTableExitWithTwo) {
  std::string out;
  EXPECT_EQ(e2e::sh(e2e::kTomsweep + " replay " + e2e::kTiny + " --ledger no-such.sqlite", &out),
            2);
  EXPECT_NE(out.find("no [adaptive] table"), std::string::npos) << out;
  EXPECT_EQ(e2e::sh(e2e::kTomsweep + " simulate " + e2e::kTiny + " --sd 1", &out), 2);
  EXPECT_NE(out.find("no [adaptive] table"), std::string::npos) << out;
}

}  // namespace
}  // namespace tom
