// End-to-end tests of ledger integrity and of one coordinator per campaign:
// real coordinator and worker processes on loopback (DDS domains kIntegrity), the
// ledger damaged under them in every way of issue 10, every result got back
// with `tomsweep recover`. Named after the fault each one injects.
#include <gtest/gtest.h>

#include <map>

#include "coordinator/ledger/ledger.h"
#include "coordinator/ledger/results_log.h"
#include "tests/workers/domains.h"
#include "tests/workers/e2e_util.h"
#include "workers/dds/dds.h"
#include "workers/protocol/protocol.h"

namespace tom {
namespace {

// This file's DDS domain ids (tests/workers/domains.h).
constexpr tom::test_domains::Range kDomains = tom::test_domains::kIntegrity;

namespace fs = std::filesystem;
using e2e::eventually;
using e2e::Process;
using e2e::worker_args;

// job -> (attempt, payload) of every committed result; empty if unreadable.
std::map<std::string, std::pair<int, nlohmann::json>> results_of(const std::string& db) {
  std::map<std::string, std::pair<int, nlohmann::json>> m;
  try {
    for (const auto& r : coord::Ledger::open_existing(db)->results())
      m[r.job] = {r.attempt, r.payload};
  } catch (const std::exception&) {
  }
  return m;
}

size_t logged_results(const std::string& db) {
  return coord::read_results_log(coord::results_log_path(db)).results.size();
}

void expect_complete(const std::string& db) {
  auto l = coord::Ledger::open_existing(db);
  std::map<std::string, int> n;
  for (const auto& r : l->results()) ++n[r.job];
  for (const auto& j : l->jobs()) {
    EXPECT_EQ(j.state, coord::JobState::kDone) << j.id << " " << coord::state_name(j.state);
    EXPECT_EQ(n[j.id], 1) << j.id;
  }
}

// Every result of `before` is in the ledger unchanged.
void expect_kept(const std::string& db,
                 const std::map<std::string, std::pair<int, nlohmann::json>>& before) {
  const auto now = results_of(db);
  for (const auto& [job, r] : before) {
    const auto it = now.find(job);
    ASSERT_NE(it, now.end()) << job << " was lost";
    EXPECT_EQ(it->second.first, r.first) << job << " ran again";
    EXPECT_EQ(it->second.second, r.second) << job;
  }
}

// True once the ledger holds jobs and every one is done.
bool all_done(const std::string& db) {
  try {
    const coord::LedgerCounts c = coord::Ledger::open_existing(db)->counts();
    return c.total > 0 && c.by_state.at(coord::JobState::kDone) == c.total;
  } catch (const std::exception&) {
    return false;
  }
}

int recover(const std::string& db, std::string* out = nullptr) {
  return e2e::sh(e2e::kTomsweep + " recover --db " + db, out);
}

TEST(LedgerIntegrity, LedgerTruncatedMidRunStopsTheCoordinatorAndRecoverGivesEveryResultBack) {
  const std::string dir = e2e::fresh_dir("truncate");
  const std::string db = dir + "/ledger.sqlite";
  auto coord =
      std::make_unique<Process>(e2e::coordinator_args(db, kDomains.arg(0)), dir + "/coord1.log");
  Process a(worker_args(kDomains.arg(0), dir + "/cache-a"), dir + "/a.log");
  Process b(worker_args(kDomains.arg(0), dir + "/cache-b"), dir + "/b.log");
  ASSERT_TRUE(eventually(180, [&] { return logged_results(db) >= 4; })) << coord->log();
  // The cut to 4096 bytes; a file still that small (everything in
  // its -wal) loses half its first page instead.
  e2e::sh("truncate -s " + std::string(fs::file_size(db) > 4096 ? "4096 " : "2048 ") + db);
  EXPECT_EQ(coord->wait(10), 1) << "a truncated ledger went unnoticed\n" << coord->log();
  EXPECT_NE(coord->log().find("ledger damaged"), std::string::npos) << coord->log();
  const size_t logged = logged_results(db);
  // Restarting on the damaged file is refused with the way out (unless every
  // page the cut removed was still in the -wal, so that nothing is damaged).
  auto again =
      std::make_unique<Process>(e2e::coordinator_args(db, kDomains.arg(0)), dir + "/coord2.log");
  ASSERT_TRUE(eventually(30, [&] {
    return again->wait(0) != -1 || again->log().find("resuming") != std::string::npos;
  })) << again->log();
  if (again->wait(0) != -1) {
    EXPECT_EQ(again->wait(0), 1) << again->log();
    EXPECT_NE(again->log().find("tomsweep recover --db " + db), std::string::npos) << again->log();
    std::string out;
    ASSERT_EQ(recover(db, &out), 0) << out;
    EXPECT_EQ(results_of(db).size(), logged) << out;
    again =
        std::make_unique<Process>(e2e::coordinator_args(db, kDomains.arg(0)), dir + "/coord3.log");
  }
  ASSERT_EQ(again->wait(300), 0) << again->log();
  expect_complete(db);
  EXPECT_GE(results_of(db).size(), logged);
  EXPECT_EQ(logged_results(db), results_of(db).size()) << "log and ledger agree";
}

TEST(LedgerIntegrity, WalDeletedAndCoordinatorKilledMidRunLosesNoResult) {
  const std::string dir = e2e::fresh_dir("walkill");
  const std::string db = dir + "/ledger.sqlite";
  auto coord =
      std::make_unique<Process>(e2e::coordinator_args(db, kDomains.arg(1)), dir + "/coord1.log");
  Process a(worker_args(kDomains.arg(1), dir + "/cache-a"), dir + "/a.log");
  Process b(worker_args(kDomains.arg(1), dir + "/cache-b"), dir + "/b.log");
  ASSERT_TRUE(eventually(180, [&] { return logged_results(db) >= 4; })) << coord->log();
  fs::remove(db + "-wal");
  coord->kill9();  // before its next tick can save the WAL
  const size_t logged = logged_results(db);
  // The restart either finds nothing lost or refuses; recover then gets all back.
  auto again =
      std::make_unique<Process>(e2e::coordinator_args(db, kDomains.arg(1)), dir + "/coord2.log");
  const auto started = std::chrono::steady_clock::now();
  ASSERT_TRUE(
      eventually(30, [&] { return again->wait(0) != -1 || results_of(db).size() >= logged; }));
  if (again->wait(0) == 1) {
    EXPECT_NE(again->log().find("went backwards"), std::string::npos) << again->log();
    std::string out;
    ASSERT_EQ(recover(db, &out), 0) << out;
    again =
        std::make_unique<Process>(e2e::coordinator_args(db, kDomains.arg(1)), dir + "/coord3.log");
  }
  (void)started;
  ASSERT_EQ(again->wait(300), 0) << again->log();
  expect_complete(db);
  EXPECT_GE(results_of(db).size(), logged);
}

TEST(LedgerIntegrity, EveryWayOfLosingAFinishedLedgerIsUndoneByRecover) {
  const std::string dir = e2e::fresh_dir("lose");
  const std::string db = dir + "/ledger.sqlite";
  {
    Process run({"run", e2e::kTiny, "--workers", "2", "--out", dir, "--domain", kDomains.arg(2),
                 "--lease", "10", "--no-report"},
                dir + "/run.log");
    ASSERT_EQ(run.wait(300), 0) << run.log();
  }
  const auto before = results_of(db);
  ASSERT_EQ(before.size(), 11u);  // 3 planners, 8 trainers
  const std::string pristine = dir + "/pristine";
  fs::create_directories(pristine);
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().filename().string().rfind("ledger.sqlite", 0) == 0)
      fs::copy(e.path(), pristine + "/" + e.path().filename().string(),
               fs::copy_options::recursive);
  // The corpus of damaged ledgers: (damage, whether `status` must already
  // refuse it: it runs no quick_check, what the refusal must say). Every one
  // stops the coordinator with exit 1 naming `recover`, which gets every
  // result back.
  const bool have_sqlite3 = std::system("command -v sqlite3 >/dev/null") == 0;
  auto sql = [&](const std::string& statement) { return "sqlite3 " + db + " '" + statement + "'"; };
  struct Damage {
    std::string how;
    bool status_refuses;
    std::string says;
    bool needs_sqlite3 = false;
  };
  const std::vector<Damage> damage{
      {"rm " + db, true, ""},
      {"rm -f " + db + " " + db + "-wal " + db + "-shm", true, ""},
      {"truncate -s 0 " + db, true, ""},
      {"truncate -s 4096 " + db, false, ""},
      {"truncate -s 8192 " + db, false, ""},
      {"dd if=/dev/zero of=" + db + " bs=4096 seek=1 count=2 conv=notrunc", false, ""},
      {"rm -f " + db + "-wal " + db + "-shm && echo 'not a ledger' > " + db, true,
       "not a tomsweep ledger"},
      {sql("ALTER TABLE jobs RENAME TO old_jobs"), true, "no jobs table", true},
      {sql("DROP TABLE results"), true, "no results table", true},
      {sql("DELETE FROM meta"), true, "no schema version", true},
      {sql("UPDATE meta SET value = 99 WHERE key = \"schema\""), true, "schema version 99", true},
  };
  for (const auto& [d, status_refuses, says, needs_sqlite3] : damage) {
    SCOPED_TRACE(d);
    if (needs_sqlite3 && !have_sqlite3) continue;  // the sqlite3 shell makes this damage
    for (const auto& e : fs::directory_iterator(dir))
      if (e.path().filename().string().rfind("ledger.sqlite", 0) == 0) fs::remove_all(e.path());
    for (const auto& e : fs::directory_iterator(pristine))
      fs::copy(e.path(), dir + "/" + e.path().filename().string(), fs::copy_options::recursive);
    ASSERT_EQ(e2e::sh(d), 0);
    std::string out;
    if (status_refuses) {
      EXPECT_EQ(e2e::sh(e2e::kTomsweep + " status --db " + db, &out), 1) << out;
      EXPECT_NE(out.find("recover"), std::string::npos) << out;
    }
    // The coordinator's own check refuses every one of them.
    EXPECT_EQ(e2e::sh(e2e::kTomsweep + " coordinator " + e2e::kTiny + " --db " + db + " --domain " +
                          kDomains.arg(2) + " --dds-config local",
                      &out),
              1)
        << out;
    EXPECT_NE(out.find("recover --db " + db), std::string::npos) << out;
    EXPECT_NE(out.find(says), std::string::npos) << out;
    ASSERT_EQ(recover(db, &out), 0) << out;
    EXPECT_NE(out.find("11 result(s)"), std::string::npos) << out;
    expect_kept(db, before);
    expect_complete(db);
  }
  std::string out;
  ASSERT_EQ(recover(db, &out), 0) << out;
  EXPECT_NE(out.find("healthy"), std::string::npos) << out;
}

TEST(OneCoordinator, SecondCoordinatorOnTheSameLedgerExitsTwoNamingTheHolder) {
  const std::string dir = e2e::fresh_dir("lock");
  const std::string db = dir + "/ledger.sqlite";
  Process first(e2e::coordinator_args(db, kDomains.arg(3)), dir + "/first.log");
  ASSERT_TRUE(eventually(30, [&] { return fs::exists(db + ".lock"); })) << first.log();
  const std::string holder = "pid " + std::to_string(first.pid());
  Process second(e2e::coordinator_args(db, kDomains.arg(4)), dir + "/second.log");
  EXPECT_EQ(second.wait(30), 2);
  EXPECT_NE(second.log().find("ledger in use by another coordinator"), std::string::npos)
      << second.log();
  EXPECT_NE(second.log().find(holder), std::string::npos) << second.log();
  Process run({"run", e2e::kTiny, "--db", db, "--out", dir + "/out", "--domain", kDomains.arg(5)},
              dir + "/run.log");
  EXPECT_EQ(run.wait(30), 2);
  EXPECT_NE(run.log().find(holder), std::string::npos) << run.log();
  std::string out;
  EXPECT_EQ(recover(db, &out), 2) << out;
  EXPECT_EQ(first.wait(0), -1) << "the holder keeps running";
  // The lock dies with its holder: a restart after SIGKILL is not blocked.
  first.kill9();
  Process third(e2e::coordinator_args(db, kDomains.arg(3)), dir + "/third.log");
  EXPECT_TRUE(eventually(30, [&] {
    return third.log().find("resuming campaign") != std::string::npos;
  })) << third.log();
}

TEST(OneCoordinator, SecondCoordinatorOfTheSameCampaignOnTheDomainRefusesToStart) {
  const std::string dir = e2e::fresh_dir("owner");
  Process first(e2e::coordinator_args(dir + "/one.sqlite", kDomains.arg(6)), dir + "/first.log");
  ASSERT_TRUE(eventually(30, [&] { return first.log().find("new campaign") != std::string::npos; }))
      << first.log();
  std::this_thread::sleep_for(std::chrono::seconds(3));  // it owns the campaign on DDS now
  Process second(e2e::coordinator_args(dir + "/two.sqlite", kDomains.arg(6)), dir + "/second.log");
  EXPECT_EQ(second.wait(30), 2) << second.log();
  const std::string log = second.log();
  EXPECT_NE(log.find("already has a coordinator"), std::string::npos) << log;
  EXPECT_NE(log.find(":" + std::to_string(first.pid())), std::string::npos) << log;
  EXPECT_NE(log.find(":" + std::to_string(second.pid())), std::string::npos) << log;
  EXPECT_EQ(first.wait(0), -1) << "the owner keeps running";
}

// Two coordinators of one campaign started together (separate ledgers, one
// domain) both used to run. The start-up handshake lets exactly one run: the
// other exits 2 naming it. Several rounds, since the race is one of timing.
TEST(OneCoordinator, TwoCoordinatorsStartedTogetherLeaveExactlyOneRunning) {
  const std::string dir = e2e::fresh_dir("together");
  for (int round = 0; round < 4; ++round) {
    SCOPED_TRACE("round " + std::to_string(round));
    const std::string r = dir + "/" + std::to_string(round);
    fs::create_directories(r);
    Process a(e2e::coordinator_args(r + "/a.sqlite", kDomains.arg(8)), r + "/a.log");
    Process b(e2e::coordinator_args(r + "/b.sqlite", kDomains.arg(8)), r + "/b.log");
    int code_a = -1, code_b = -1;
    ASSERT_TRUE(eventually(30,
                           [&] {
                             code_a = a.wait(0);
                             code_b = b.wait(0);
                             return code_a != -1 || code_b != -1;
                           }))
        << a.log() << b.log();
    // The handshake is over within 2 s of each start: the other one stays.
    std::this_thread::sleep_for(std::chrono::seconds(3));
    code_a = a.wait(0);
    code_b = b.wait(0);
    const bool a_lost = code_a == 2, b_lost = code_b == 2;
    ASSERT_TRUE(a_lost != b_lost) << code_a << " " << code_b << "\n" << a.log() << b.log();
    Process& loser = a_lost ? a : b;
    Process& winner = a_lost ? b : a;
    EXPECT_EQ(winner.wait(0), -1) << winner.log();
    const std::string log = loser.log();
    EXPECT_NE(log.find(":" + std::to_string(winner.pid())), std::string::npos) << log;
    EXPECT_NE(log.find("refuses to start"), std::string::npos) << log;
    winner.kill9();
  }
}

// A rival that announces the campaign after its owner (as a second
// coordinator would if it got past its start-up check) and assigns every job
// to the worker, or takes it back, again and again: the worker follows only
// the owner, says so once, and the campaign completes with one result per
// job. The rival is this test's own participant.
TEST(OneCoordinator, AWorkerIgnoresJobsOfACoordinatorThatDoesNotOwnTheCampaign) {
  const std::string dir = e2e::fresh_dir("rival");
  const std::string db = dir + "/ledger.sqlite";
  Process coord(e2e::coordinator_args(db, kDomains.arg(9)), dir + "/coord.log");
  std::vector<std::string> wargs = worker_args(kDomains.arg(9), dir + "/cache");
  wargs.insert(wargs.end(), {"--id", "loyal"});
  Process worker(wargs, dir + "/worker.log");
  ASSERT_TRUE(eventually(60, [&] {
    return worker.log().find("following coordinator") != std::string::npos;
  })) << worker.log();

  std::string campaign_id, rival_guid;
  {
    dds::Participant rival(kDomains[9], dds::local_config());
    rival_guid = dds::to_hex(rival.guid());
    dds::Topic<protocol::Campaign> tc(rival);
    dds::Topic<protocol::Job> tj(rival);
    dds::Reader<protocol::Campaign> campaigns(rival, tc, protocol::qos::campaign());
    dds::Reader<protocol::Job> jobs(rival, tj, protocol::qos::job());
    dds::Writer<protocol::Campaign> announce(rival, tc, protocol::qos::campaign());
    dds::Writer<protocol::Job> assign(rival, tj, protocol::qos::job());
    protocol::Campaign fake;
    ASSERT_TRUE(eventually(30, [&] {
      for (auto& c : campaigns.take_data()) fake = c;
      return !fake.campaign_id.empty();
    }));
    campaign_id = fake.campaign_id;
    fake.coordinator = "rival:1";
    fake.started_unix_ms += 1;  // its own ledger
    fake.state = protocol::CampaignState::kRunning;
    std::map<std::string, protocol::Job> seen;  // the owner's jobs, by id
    // Until every job is done: the rival leaves before the owner does (once
    // the owner is gone, the next coordinator to announce the campaign would
    // rightly be followed).
    // The check comes right before the writes: checked before the 200 ms
    // sleep, the owner could finish and leave in between, and the loyal
    // worker would then rightly follow the rival.
    for (int round = 0; round < 1500; ++round) {
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
      for (auto& j : jobs.take())
        if (j.info.valid && j.info.publication != assign.instance_handle())
          seen[j.data.job_id] = j.data;
      if (all_done(db) || coord.wait(0) != -1) break;
      announce.write(fake);
      for (const auto& [id, j] : seen) {
        protocol::Job forged = j;
        forged.worker_id = "loyal";
        forged.attempt = 77;
        forged.state = round % 2 ? protocol::JobState::kAssigned : protocol::JobState::kPending;
        assign.write(forged);
      }
    }
  }
  ASSERT_EQ(coord.wait(300), 0) << coord.log();
  expect_complete(db);
  const std::string log = worker.log();
  EXPECT_EQ(log.find("attempt 77"), std::string::npos) << log;
  EXPECT_EQ(log.find("taken back"), std::string::npos) << log;
  const std::string ignored =
      "ignoring campaign " + campaign_id + " samples of participant " + rival_guid;
  const size_t at = log.find(ignored);
  EXPECT_NE(at, std::string::npos) << log;
  EXPECT_EQ(log.find("ignoring campaign", at + 1), std::string::npos)
      << "one line, not one a sample";
  EXPECT_TRUE(
      coord::Ledger::open_existing(db)->events(10, coord::EventKind::kRejectedResult).empty());
}

TEST(OneCoordinator, TwoDifferentCampaignsOnOneDomainCompleteSideBySide) {
  const std::string dir = e2e::fresh_dir("twocampaigns");
  const std::string other = dir + "/other.toml";
  {
    std::string text = e2e::slurp(e2e::kTiny);
    // Another name and root seed: other jobs (identical job descriptors in
    // two campaigns would share DDS instances; see docs/orchestration.md).
    text.replace(text.find("name = \"tiny\""), 13, "name = \"other\"");
    text.replace(text.find("root_seed = 5"), 13, "root_seed = 6");
    std::ofstream(other) << text;
  }
  Process c1(e2e::coordinator_args(dir + "/one.sqlite", kDomains.arg(7)), dir + "/c1.log");
  Process c2(e2e::coordinator_args(dir + "/two.sqlite", kDomains.arg(7), other), dir + "/c2.log");
  Process a(worker_args(kDomains.arg(7), dir + "/cache-a"), dir + "/a.log");
  Process b(worker_args(kDomains.arg(7), dir + "/cache-b"), dir + "/b.log");
  EXPECT_EQ(c1.wait(400), 0) << c1.log();
  EXPECT_EQ(c2.wait(400), 0) << c2.log();
  expect_complete(dir + "/one.sqlite");
  expect_complete(dir + "/two.sqlite");
}

}  // namespace
}  // namespace tom
