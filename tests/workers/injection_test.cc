// A participant on the campaign's domain that publishes malformed or foreign
// Result samples cannot corrupt the ledger: the coordinator rejects and logs
// every one. Real coordinator process; the intruder is this test, on its domain.
#include <gtest/gtest.h>

#include "coordinator/ledger/ledger.h"
#include "tests/support/fake_worker.h"
#include "tests/workers/domains.h"
#include "tests/workers/e2e_util.h"
#include "workers/dds/dds.h"
#include "workers/protocol/protocol.h"

namespace tom {
namespace {

// This file's DDS domain ids (tests/workers/domains.h).
constexpr tom::test_domains::Range kDomains = tom::test_domains::kInjection;

using e2e::eventually;
using e2e::Process;

TEST(ResultInjection, MalformedAndForeignResultsAreRejectedAndLogged) {
  const std::string dir = e2e::fresh_dir("inject");
  const std::string db = dir + "/ledger.sqlite";
  Process coord(e2e::coordinator_args(db, kDomains.arg(0), e2e::kTiny, "60"), dir + "/coord.log");

  // Pose as a planner worker and wait to be handed a job.
  test::FakeWorker me(kDomains[0], "intruder:1");
  dds::Topic<protocol::Result> tr(me.participant);
  dds::Writer<protocol::Result> results(me.participant, tr, protocol::qos::result());
  const protocol::Job mine = me.wait_for_a_job(60);
  ASSERT_FALSE(mine.job_id.empty()) << coord.log();

  auto result = [&](const std::string& job, const std::string& campaign,
                    const std::string& payload) {
    protocol::Result r;
    r.job_id = job;
    r.attempt = mine.attempt;
    r.worker_id = me.me.worker_id;
    r.campaign_id = campaign;
    r.ok = true;
    r.payload_json = payload;
    r.dataset_id = job;
    results.write(r);
  };
  result("deadbeefdeadbeef", mine.campaign_id, R"({"content_hash":"00"})");  // unknown job
  result(mine.job_id, "0000000000000000", R"({"content_hash":"00"})");       // foreign campaign
  result(mine.job_id, mine.campaign_id,
         R"({"content_hash":"00","mean_steps":NaN})");               // NaN: not JSON
  result(mine.job_id, mine.campaign_id, R"({"mean_steps":1e999})");  // overflows to inf
  result(mine.job_id, mine.campaign_id, "garbage");                  // not JSON at all

  ASSERT_TRUE(eventually(30, [&] {
    try {
      return coord::Ledger::open_existing(db)
                 ->events(100, coord::EventKind::kRejectedResult)
                 .size() >= 5;
    } catch (const std::exception&) {
      return false;
    }
  })) << coord.log();
  auto ledger = coord::Ledger::open_existing(db);
  EXPECT_TRUE(ledger->results().empty());
  const auto job = ledger->job(mine.job_id);
  ASSERT_TRUE(job);
  EXPECT_NE(job->state, coord::JobState::kDone);
  EXPECT_GE(ledger->counts().rejected, 5);
  EXPECT_NE(coord.log().find("rejected"), std::string::npos);
}

}  // namespace
}  // namespace tom
