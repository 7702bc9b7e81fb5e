// tomsweep monitor shows a running campaign from DDS alone (DDS domains: kMonitor).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <sstream>
#include <thread>

#include "coordinator/ledger/ledger.h"
#include "tests/support/fake_worker.h"
#include "tests/workers/domains.h"
#include "tests/workers/e2e_util.h"
#include "tests/workers/watcher_checks.h"
#include "workers/dds/dds.h"
#include "workers/protocol/protocol.h"

// Last: its macros (via the OpenSSL and zlib headers) break Eigen's templates.
#include <httplib.h>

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

// Issue 28: a participant publishing Results (failures and a trainer's
// result), Progress, a Worker announcement and a done Job under worker
// 'realw's id, which the coordinator bound to another participant, is listed
// as unverified by `monitor --once --json` and the dashboard's /api/state and
// never shown as real. Open domain (the secure one binds the same way, by the
// participant, authenticated there).
TEST(Monitor, ForgedSamplesUnderAnotherWorkersIdAreNeverShownAsReal) {
  const std::vector<std::string> kForgedTopics = {"Result", "Progress", "Worker", "Job"};
  const std::string dir = e2e::fresh_dir("monitor_forged");
  const std::string db = dir + "/ledger.sqlite";
  Process coord(e2e::coordinator_args(db, kDomains.arg(2), e2e::kTiny, "60"), dir + "/coord.log");
  test::FakeWorker real(kDomains[2], "realw");
  dds::Topic<protocol::Progress> real_tp(real.participant);
  dds::Writer<protocol::Progress> real_progress(real.participant, real_tp,
                                                protocol::qos::progress());
  const protocol::Job mine = real.wait_for_a_job(60);
  ASSERT_FALSE(mine.job_id.empty()) << coord.log();

  Process board(
      {"monitor", "--http", "127.0.0.1:0", "--domain", kDomains.arg(2), "--dds-config", "local"},
      dir + "/board.log");
  int port = 0;
  ASSERT_TRUE(eventually(20, [&] {
    std::smatch m;
    const std::string log = board.log();
    if (std::regex_search(log, m, std::regex("dashboard at http://127\\.0\\.0\\.1:([0-9]+)/")))
      port = std::stoi(m[1]);
    return port > 0;
  })) << board.log();
  auto state = [&] {
    httplib::Client c("127.0.0.1", port);
    c.set_read_timeout(5, 0);
    auto r = c.Get("/api/state");
    return r && r->status == 200 ? nlohmann::json::parse(r->body) : nlohmann::json();
  };
  ASSERT_TRUE(eventually(30, [&] {
    const auto s = state();
    return s.is_object() && !s["campaigns"].empty() && !s["jobs"].empty();
  })) << board.log();
  Process once({"monitor", "--domain", kDomains.arg(2), "--dds-config", "local", "--once", "--json",
                "--seconds", "10"},
               dir + "/once.log");
  Process text({"monitor", "--domain", kDomains.arg(2), "--dds-config", "local", "--once",
                "--seconds", "10"},
               dir + "/text.log");

  // The forger: its own participant, writing under realw's id.
  dds::Participant evil(kDomains[2], dds::local_config());
  dds::Topic<protocol::Worker> tw(evil);
  dds::Topic<protocol::Progress> tp(evil);
  dds::Topic<protocol::Result> tr(evil);
  dds::Topic<protocol::Job> tj(evil);
  dds::Writer<protocol::Worker> fw(evil, tw, protocol::qos::worker());
  dds::Writer<protocol::Progress> fp(evil, tp, protocol::qos::progress());
  dds::Writer<protocol::Result> fr(evil, tr, protocol::qos::result());
  dds::Writer<protocol::Job> fj(evil, tj, protocol::qos::job());
  dds::Reader<protocol::Job> jobs(evil, tj, protocol::qos::job());
  std::set<std::string> trainers;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(12);
  for (int i = 0; std::chrono::steady_clock::now() < end; ++i) {
    for (const auto& j : jobs.take_data())
      if (j.kind == protocol::JobKind::kTrain) trainers.insert(j.job_id);
    protocol::Progress p;
    p.job_id = mine.job_id;
    p.attempt = mine.attempt;
    p.worker_id = "realw";
    p.campaign_id = mine.campaign_id;
    p.message = "REAL progress";
    real_progress.write(p);
    p.epoch = 99;
    p.total_epochs = 100;
    p.accuracy = 0.999;
    p.message = "FORGED progress";
    fp.write(p);
    protocol::Worker w = real.me;
    w.host = "evil";
    fw.write(w);
    protocol::Job done = mine;
    done.state = protocol::JobState::kDone;
    fj.write(done);
    protocol::Result r;
    r.job_id = mine.job_id;
    r.attempt = mine.attempt;
    r.worker_id = "realw";
    r.campaign_id = mine.campaign_id;
    r.ok = false;
    r.error = "FORGED failure by evil " + std::to_string(i);
    fr.write(r);
    for (const std::string& t : trainers) {
      r.job_id = t;
      r.attempt = 1;
      r.ok = i % 2 == 0;
      r.payload_json = "{}";
      fr.write(r);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
  }
  e2e::expect_only_what_the_coordinator_trusts(state(), mine.job_id, kForgedTopics, "/api/state");
  ASSERT_EQ(once.wait(30), 0) << once.log();
  e2e::expect_only_what_the_coordinator_trusts(e2e::last_json_line(once.log()), mine.job_id,
                                               kForgedTopics, "monitor --once --json");
  // The terminal view: forged samples only in its unverified section.
  ASSERT_EQ(text.wait(30), 0) << text.log();
  const std::string view = text.log();
  const auto unverified = view.find("\nunverified (");
  ASSERT_NE(unverified, std::string::npos) << view;
  EXPECT_EQ(view.substr(0, unverified).find("FORGED"), std::string::npos) << view;
  EXPECT_EQ(view.find("\nfailures\n"), std::string::npos) << view;
  EXPECT_NE(view.find("REAL progress"), std::string::npos) << view;
  // (the section lists the last 10 kinds; /api/state above had every topic)
  EXPECT_NE(view.find("worker 'realw'", unverified), std::string::npos) << view;
  // The coordinator refused the same samples.
  EXPECT_TRUE(coord::Ledger::open_existing(db)->results().empty());
  board.terminate();
  EXPECT_EQ(board.wait(5), 0) << board.log();
}

}  // namespace
}  // namespace tom
