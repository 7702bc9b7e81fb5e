// tomsweep monitor shows a running campaign from DDS alone (domain 215).
#include <gtest/gtest.h>

#include "tests/workers/e2e_util.h"

namespace tom {
namespace {

using e2e::eventually;
using e2e::Process;

TEST(Monitor, ShowsTheCampaignItsWorkersAndTheirJobs) {
  const std::string dir = e2e::fresh_dir("monitor");
  Process run({"run", e2e::kTiny, "--workers", "2", "--out", dir, "--domain", "215"},
              dir + "/run.log");
  // Wait until the campaign is under way, then listen for a few seconds.
  ASSERT_TRUE(eventually(60, [&] { return run.log().find("joined") != std::string::npos; }))
      << run.log();
  Process mon({"monitor", "--domain", "215", "--once", "--seconds", "4"}, dir + "/monitor.log");
  ASSERT_EQ(mon.wait(60), 0) << mon.log();
  const std::string out = mon.log();
  EXPECT_NE(out.find("campaign tiny"), std::string::npos) << out;
  EXPECT_NE(out.find("alive"), std::string::npos) << out;
  EXPECT_NE(out.find("slots"), std::string::npos) << out;
  EXPECT_EQ(run.wait(240), 0) << run.log();
}

TEST(Monitor, BadOptionsExitWithCodeTwo) {
  const std::string dir = e2e::fresh_dir("monitor_bad");
  EXPECT_EQ(Process({"monitor", "--domain", "999", "--once"}, dir + "/a.log").wait(30), 2);
  EXPECT_EQ(Process({"monitor", "--dds-config", "/no/such.xml", "--once"}, dir + "/b.log").wait(30),
            2);
}

}  // namespace
}  // namespace tom
