// End-to-end tests of the faults that must cost no attempt and lose nothing:
// a worker restarted with its id, an interrupted `run`, a full disk on a
// worker, diverged training, `tomsweep retry`, and a chaos run. Real
// processes on loopback, DDS domains kFaults, each test named as its fault.
#include <gtest/gtest.h>
#include <sys/prctl.h>

#include <map>
#include <random>

#include "coordinator/ledger/ledger.h"
#include "tests/workers/domains.h"
#include "tests/workers/e2e_util.h"

namespace tom {
namespace {

// This file's DDS domain ids (tests/workers/domains.h).
constexpr tom::test_domains::Range kDomains = tom::test_domains::kFaults;

namespace fs = std::filesystem;
using e2e::eventually;
using e2e::Process;
using e2e::worker_args;

bool trainer_running_on(const std::string& db, const std::string& worker, std::string* job) {
  try {
    for (const auto& j : coord::Ledger::open_existing(db)->jobs_in_state(coord::JobState::kRunning))
      if (j.kind == coord::JobKind::kTrain && j.worker == worker) {
        *job = j.id;
        return true;
      }
  } catch (const std::exception&) {
  }
  return false;
}

// Every job done with exactly one result, none failed, and no attempt of
// any job ended as "failed" (nothing here is a job fault).
void expect_complete_without_failures(const std::string& db) {
  auto l = coord::Ledger::open_existing(db);
  std::map<std::string, int> n;
  for (const auto& r : l->results()) ++n[r.job];
  for (const auto& j : l->jobs()) {
    EXPECT_EQ(j.state, coord::JobState::kDone) << j.id << " " << coord::state_name(j.state);
    EXPECT_EQ(n[j.id], 1) << j.id;
  }
  EXPECT_EQ(l->counts().by_state.at(coord::JobState::kFailed), 0);
  EXPECT_TRUE(l->events(100, coord::EventKind::kAttemptFailed).empty())
      << l->events(1, coord::EventKind::kAttemptFailed)[0].message;
  EXPECT_TRUE(l->events(100, coord::EventKind::kJobFailed).empty());
}

// The restarted worker's new participant takes the id over once the killed
// one's participant is gone (Senders::note_announcers).
TEST(Faults, RestartedWorkerWithTheSameIdReleasesItsJobAtOnce) {
  const std::string dir = e2e::fresh_dir("sameid");
  const std::string db = dir + "/ledger.sqlite";
  Process coord(e2e::coordinator_args(db, kDomains.arg(0), e2e::kTiny, "120"),
                dir + "/coord.log");  // a lease far too long to help
  std::vector<std::string> args = worker_args(kDomains.arg(0), dir + "/cache");
  args.insert(args.end(), {"--id", "fixed-worker"});
  auto w = std::make_unique<Process>(args, dir + "/w1.log");
  std::string job;
  ASSERT_TRUE(eventually(180, [&] { return trainer_running_on(db, "fixed-worker", &job); }))
      << coord.log();
  w->kill9();
  const auto restarted = std::chrono::steady_clock::now();
  w = std::make_unique<Process>(args, dir + "/w2.log");
  // The job is handed out again within seconds, not after the 120 s lease:
  // released when the new process announces itself ("restarted", pid
  // changed) or, if it starts slower than the old one's 5 s DDS liveliness
  // lease, when that lapses ("lost its liveliness").
  ASSERT_TRUE(eventually(30, [&] {
    return coord.log().find(job + " -> fixed-worker (attempt 2)") != std::string::npos;
  })) << coord.log();
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - restarted).count(),
            30.0);
  EXPECT_TRUE(coord.log().find("worker fixed-worker restarted") != std::string::npos ||
              coord.log().find("worker fixed-worker lost its liveliness") != std::string::npos)
      << coord.log();
  ASSERT_EQ(coord.wait(300), 0) << coord.log();
  expect_complete_without_failures(db);
  EXPECT_GE(coord::Ledger::open_existing(db)->job(job)->attempt, 2);
}

TEST(Faults, InterruptedRunCostsNoAttemptAndResumes) {
  const std::string dir = e2e::fresh_dir("sigint");
  const std::string db = dir + "/ledger.sqlite";
  const std::vector<std::string> args{
      "run",           e2e::kTiny, "--workers", "2",           "--out",          dir, "--domain",
      kDomains.arg(1), "--lease",  "10",        "--no-report", "--max-attempts", "1"};
  {
    Process run(args, dir + "/run1.log");
    std::string job;
    ASSERT_TRUE(eventually(180, [&] {
      try {
        for (const auto& j :
             coord::Ledger::open_existing(db)->jobs_in_state(coord::JobState::kRunning))
          if (j.kind == coord::JobKind::kTrain) return true;
      } catch (const std::exception&) {
      }
      return false;
    })) << run.log();
    ::kill(run.pid(), SIGINT);
    EXPECT_EQ(run.wait(60), 1) << run.log();
    EXPECT_NE(run.log().find("interrupted job(s) back in the queue"), std::string::npos)
        << run.log();
  }
  {
    auto l = coord::Ledger::open_existing(db);
    EXPECT_EQ(l->counts().by_state.at(coord::JobState::kFailed), 0)
        << "an interrupt used up the only attempt";
    EXPECT_EQ(l->counts().by_state.at(coord::JobState::kRunning), 0);
  }
  Process again(args, dir + "/run2.log");
  ASSERT_EQ(again.wait(300), 0) << again.log();
  expect_complete_without_failures(db);
}

// tomsweep worker inside its own mount namespace with CACHE on a tiny tmpfs.
pid_t worker_on_full_disk(const std::string& domain, const std::string& cache,
                          const std::string& log) {
  fs::create_directories(cache);
  const pid_t pid = fork();
  if (pid == 0) {
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    std::FILE* f = std::freopen(log.c_str(), "a", stdout);
    if (f) dup2(fileno(stdout), STDERR_FILENO);
    const std::string cmd = "mount -t tmpfs -o size=64k tmpfs '" + cache + "' && exec " +
                            e2e::kTomsweep + " worker --domain " + domain +
                            " --dds-config local --slots 1 --cache '" + cache + "'";
    execlp("unshare", "unshare", "-m", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  return pid;
}

// The worker withdraws right after its last announcement; the coordinator
// must see that end on the announcement itself (it used to miss it under
// load, hand the job to the dead worker on every lease expiry and fail it as
// lost 10 times).
TEST(Faults, FullDiskOnAWorkerStopsItWithOneLineAndCostsNoAttempt) {
  std::string out;
  if (e2e::sh("unshare -m true", &out) != 0) GTEST_SKIP() << "no mount namespaces: " << out;
  const std::string dir = e2e::fresh_dir("fulldisk");
  const std::string db = dir + "/ledger.sqlite";
  Process coord(e2e::coordinator_args(db, kDomains.arg(2), e2e::kTiny, "10"), dir + "/coord.log");
  const std::string full_log = dir + "/full.log";
  const pid_t full = worker_on_full_disk(kDomains.arg(2), dir + "/full-cache", full_log);
  int status = 0;
  bool exited = false;
  ASSERT_TRUE(eventually(180, [&] {
    exited = waitpid(full, &status, WNOHANG) == full;
    return exited;
  })) << e2e::slurp(full_log);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 1) << status << e2e::slurp(full_log);
  const std::string log = e2e::slurp(full_log);
  EXPECT_NE(log.find(dir + "/full-cache"), std::string::npos) << "the path is named\n" << log;
  EXPECT_TRUE(log.find("no space left") != std::string::npos ||
              log.find("No space left") != std::string::npos)
      << log;
  // A healthy worker finishes the campaign; the full disk cost no attempt.
  Process healthy(worker_args(kDomains.arg(2), dir + "/cache"), dir + "/healthy.log");
  ASSERT_EQ(coord.wait(300), 0) << coord.log();
  expect_complete_without_failures(db);
}

TEST(Faults, DivergedTrainingIsAnExplicitOutcomeAndNeverANull) {
  const std::string dir = e2e::fresh_dir("diverged");
  const std::string campaign = dir + "/diverge.toml";
  {
    std::string text = e2e::slurp(e2e::kTiny);
    text.replace(text.find("name = \"tiny\""), 13, "name = \"diverge\"");
    text += "l2 = 1e38\n";  // under [training]: float32 overflows, an L2 term of infinity
    std::ofstream(campaign) << text;
  }
  Process run({"run", campaign, "--workers", "2", "--out", dir, "--domain", kDomains.arg(3),
               "--lease", "10"},
              dir + "/run.log");
  ASSERT_EQ(run.wait(300), 0) << run.log();
  auto l = coord::Ledger::open_existing(dir + "/ledger.sqlite");
  const auto trainers = l->results(coord::JobKind::kTrain);
  ASSERT_EQ(trainers.size(), 8u);
  for (const auto& r : trainers) {
    ASSERT_TRUE(r.payload.at("train").contains("diverged")) << r.payload.dump();
    EXPECT_EQ(r.payload.at("train").at("diverged").at("epoch"), 1);
    EXPECT_EQ(r.payload.dump().find("null"), std::string::npos) << r.payload.dump();
  }
  EXPECT_NE(run.log().find("8 run(s) diverged"), std::string::npos) << run.log();
}

TEST(Faults, RetryPutsFailedJobsBackAndRefusesBadArguments) {
  const std::string dir = e2e::fresh_dir("retry");
  const std::string db = dir + "/ledger.sqlite";
  const coord::Campaign c = coord::load_campaign(e2e::kTiny);
  std::string failed_job;
  {
    auto l = coord::Ledger::open(db, c.canonical());
    l->insert_jobs(coord::expand_jobs(c));
    failed_job = l->ready_jobs(1).at(0);
    auto a = l->assign(failed_job, "w", 30);
    ASSERT_EQ(l->fail(failed_job, a->attempt, "w", "boom", 1), coord::FailOutcome::kFailed);
  }
  std::string out;
  EXPECT_EQ(e2e::sh(e2e::kTomsweep + " retry --db " + db, &out), 2) << out;
  EXPECT_EQ(e2e::sh(e2e::kTomsweep + " retry --db " + db + " no-such-job", &out), 2) << out;
  EXPECT_NE(out.find("no-such-job"), std::string::npos) << out;
  ASSERT_EQ(e2e::sh(e2e::kTomsweep + " retry --db " + db + " --failed", &out), 0) << out;
  EXPECT_NE(out.find("1 job(s) back in the queue"), std::string::npos) << out;
  auto l = coord::Ledger::open_existing(db);
  EXPECT_EQ(l->job(failed_job)->state, coord::JobState::kPending);
  EXPECT_EQ(l->events(10, coord::EventKind::kRetried).size(), 1u);
}

int results_in(const std::string& db) {
  try {
    return coord::Ledger::open_existing(db)->counts().results;
  } catch (const std::exception&) {
    return 0;
  }
}

// Random worker kills every few seconds and two coordinator kills (after 3
// and after 9 of the 19 results) during one campaign: every job ends done
// with one result, none failed. The kill schedule is seeded.
TEST(SlowChaos, RandomWorkerKillsAndTwoCoordinatorKillsEndWithEveryJobDoneOnce) {
  const std::string dir = e2e::fresh_dir("chaos");
  const std::string db = dir + "/ledger.sqlite";
  const std::string campaign = std::string(TOM_SOURCE_DIR) + "/tests/data/chaos.toml";
  const std::vector<std::string> cargs = e2e::coordinator_args(db, kDomains.arg(4), campaign, "6");
  std::mt19937 rng(10);  // seeded: the same kill schedule every run
  auto coord = std::make_unique<Process>(cargs, dir + "/coord0.log");
  std::vector<std::unique_ptr<Process>> w;
  for (int i = 0; i < 3; ++i)
    w.push_back(
        std::make_unique<Process>(worker_args(kDomains.arg(4), dir + "/cache-" + std::to_string(i)),
                                  dir + "/w" + std::to_string(i) + ".log"));
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  int coord_kills = 0, worker_kills = 0, generation = 0;
  while (coord->wait(0) == -1 && elapsed() < 600) {
    // Often enough that a quick machine, which ends the campaign in about
    // 30 s, still sees at least five kills (3-6 s between them gave 4).
    std::this_thread::sleep_for(std::chrono::milliseconds(1500 + rng() % 2000));
    const int done = results_in(db);
    if (done >= 16) continue;  // the last few: let it finish
    const size_t victim = rng() % w.size();
    w[victim]->kill9();
    ++worker_kills;
    w[victim] = std::make_unique<Process>(
        worker_args(kDomains.arg(4), dir + "/cache-" + std::to_string(victim)),
        dir + "/w" + std::to_string(victim) + "-" + std::to_string(++generation) + ".log");
    if ((coord_kills == 0 && done >= 3) || (coord_kills == 1 && done >= 9)) {
      coord->kill9();
      ++coord_kills;
      coord =
          std::make_unique<Process>(cargs, dir + "/coord" + std::to_string(coord_kills) + ".log");
    }
  }
  ASSERT_EQ(coord->wait(300), 0) << coord->log();
  EXPECT_EQ(coord_kills, 2) << "the campaign ended before both coordinator kills";
  EXPECT_GE(worker_kills, 5);
  std::printf("chaos: %d worker kills, %d coordinator kills, %.0f s\n", worker_kills, coord_kills,
              elapsed());
  expect_complete_without_failures(db);
  EXPECT_EQ(coord::Ledger::open_existing(db)->jobs().size(), 19u);
}

}  // namespace
}  // namespace tom
