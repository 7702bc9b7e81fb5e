// A worker of another build joins a campaign: the coordinator serves it, says
// so once in its log and as a ledger event (every trainer result names its
// build: Orchestrator.AReassignedTrainerResumesFromItsCheckpointOnTheSameHost).
// Real coordinator process; the other build is this test, announcing itself
// with another version on the campaign's domain.
#include <gtest/gtest.h>

#include "coordinator/ledger/ledger.h"
#include "tests/support/fake_worker.h"
#include "tests/workers/domains.h"
#include "tests/workers/e2e_util.h"
#include "workers/nodes/version.h"

namespace tom {
namespace {

// This file's DDS domain ids (tests/workers/domains.h).
constexpr tom::test_domains::Range kDomains = tom::test_domains::kMixedBuilds;

using e2e::eventually;
using e2e::Process;

TEST(MixedBuilds, AWorkerOfAnotherBuildIsServedAndNamedOnceInTheLogAndTheLedger) {
  const std::string dir = e2e::fresh_dir("mixed_builds");
  const std::string db = dir + "/ledger.sqlite";
  Process coord(e2e::coordinator_args(db, kDomains.arg(0), e2e::kTiny, "60"), dir + "/coord.log");

  test::FakeWorker old(kDomains[0], "old-build:1");
  old.me.version = "tomsweep 0.0.9 (0123456789ab)";
  // Announced again and again until handed a job: named once all the same.
  ASSERT_FALSE(old.wait_for_a_job(60).job_id.empty()) << coord.log();

  std::vector<coord::Event> events;
  ASSERT_TRUE(eventually(30, [&] {
    try {
      events = coord::Ledger::open_existing(db)->events(100, coord::EventKind::kMixedBuild);
    } catch (const std::exception&) {
      return false;
    }
    return !events.empty();
  })) << coord.log();
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].worker, old.me.worker_id);
  EXPECT_NE(events[0].message.find("tomsweep 0.0.9 (0123456789ab)"), std::string::npos)
      << events[0].message;
  EXPECT_NE(events[0].message.find(workers::version()), std::string::npos) << events[0].message;
  const std::string log = coord.log();
  EXPECT_NE(log.find("results of this campaign may differ by build"), std::string::npos) << log;
}

}  // namespace
}  // namespace tom
