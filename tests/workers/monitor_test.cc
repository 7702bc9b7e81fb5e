// tomsweep monitor shows a running campaign from DDS alone (DDS domains: kMonitor).
#include <gtest/gtest.h>

#include <thread>

#include "tests/workers/domains.h"
#include "tests/workers/e2e_util.h"

namespace tom {
namespace {

// This file's DDS domain ids (tests/workers/domains.h).
constexpr tom::test_domains::Range kDomains = tom::test_domains::kMonitor;

using e2e::eventually;
using e2e::Process;

TEST(Monitor, ShowsTheCampaignItsWorkersAndTheirJobs) {
  const std::string dir = e2e::fresh_dir("monitor");
  const std::string db = dir + "/ledger.sqlite";
  // Workers outlive the campaign, so they are alive whenever the monitor looks.
  Process coord(e2e::coordinator_args(db, kDomains.arg(1), e2e::kTiny, "30"), dir + "/coord.log");
  Process a(e2e::worker_args(kDomains.arg(1), dir + "/a"), dir + "/a.log");
  Process b(e2e::worker_args(kDomains.arg(1), dir + "/b"), dir + "/b.log");
  ASSERT_TRUE(eventually(60, [&] { return coord.log().find("joined") != std::string::npos; }))
      << coord.log();
  // 8 s: on a loaded machine discovery alone can take a few seconds.
  Process mon({"monitor", "--domain", kDomains.arg(1), "--once", "--seconds", "8"},
              dir + "/monitor.log");
  ASSERT_EQ(mon.wait(60), 0) << mon.log();
  const std::string out = mon.log();
  EXPECT_NE(out.find("campaign tiny"), std::string::npos) << out;
  EXPECT_NE(out.find("alive"), std::string::npos) << out;
  EXPECT_NE(out.find("slots"), std::string::npos) << out;
  EXPECT_NE(out.find("roles plan,train"), std::string::npos) << out;
  EXPECT_EQ(coord.wait(240), 0) << coord.log();
}

TEST(Monitor, ShowsAWorkerThatStoppedAsStoppedAndOneThatWasKilledAsLost) {
  const std::string dir = e2e::fresh_dir("monitor_stopped");
  Process a({"worker", "--domain", kDomains.arg(0), "--dds-config", "local", "--id", "clean",
             "--cache", dir + "/a"},
            dir + "/a.log");
  Process b({"worker", "--domain", kDomains.arg(0), "--dds-config", "local", "--id", "killed",
             "--cache", dir + "/b"},
            dir + "/b.log");
  Process mon({"monitor", "--domain", kDomains.arg(0), "--once", "--seconds", "20"},
              dir + "/monitor.log");
  // Both workers up (a loaded machine takes seconds to start a process), then
  // time for the monitor to discover them before one stops and one dies.
  ASSERT_TRUE(eventually(30,
                         [&] {
                           return a.log().find("worker clean:") != std::string::npos &&
                                  b.log().find("worker killed:") != std::string::npos;
                         }))
      << a.log() << b.log();
  std::this_thread::sleep_for(std::chrono::seconds(4));
  a.terminate();
  b.kill9();
  ASSERT_EQ(mon.wait(60), 0) << mon.log();
  const std::string out = mon.log();
  EXPECT_NE(out.find("clean                        stopped"), std::string::npos) << out;
  EXPECT_NE(out.find("killed                       LOST"), std::string::npos) << out;
  EXPECT_EQ(a.wait(10), 0) << a.log();
}

TEST(Monitor, BadOptionsExitWithCodeTwo) {
  const std::string dir = e2e::fresh_dir("monitor_bad");
  EXPECT_EQ(Process({"monitor", "--domain", "999", "--once"}, dir + "/a.log").wait(30), 2);
  EXPECT_EQ(Process({"monitor", "--dds-config", "/no/such.xml", "--once"}, dir + "/b.log").wait(30),
            2);
}

}  // namespace
}  // namespace tom
