// End-to-end tests of the orchestrator: real coordinator and worker processes
// on loopback, each test on its own DDS domain id (kOrchestrator), killed with
// SIGKILL at awkward moments; the ledger is checked afterwards.
#include <gtest/gtest.h>

#include <map>
#include <set>

#include "coordinator/ledger/ledger.h"
#include "sps/api.h"
#include "tests/workers/domains.h"
#include "tests/workers/e2e_util.h"
#include "workers/nodes/version.h"

namespace tom {
namespace {

// This file's DDS domain ids (tests/workers/domains.h).
constexpr tom::test_domains::Range kDomains = tom::test_domains::kOrchestrator;

using e2e::eventually;
using e2e::Process;
using e2e::worker_args;

std::unique_ptr<coord::Ledger> open_ledger(const std::string& db) {
  return coord::Ledger::open_existing(db);
}

// Every trainer job has exactly one committed result and is done.
void expect_complete(const std::string& db) {
  auto ledger = open_ledger(db);
  const auto jobs = ledger->jobs();
  ASSERT_FALSE(jobs.empty());
  std::map<std::string, int> results;
  for (const auto& r : ledger->results()) ++results[r.job];
  for (const auto& j : jobs) {
    EXPECT_EQ(j.state, coord::JobState::kDone) << j.id << " " << coord::state_name(j.state);
    EXPECT_EQ(results[j.id], 1) << j.id;
  }
  EXPECT_EQ(ledger->results().size(), jobs.size());
}

bool some_trainer_running(const std::string& db, std::string* worker, std::string* job) {
  if (!std::filesystem::exists(db)) return false;
  try {
    auto ledger = open_ledger(db);
    for (const auto& j : ledger->jobs_in_state(coord::JobState::kRunning))
      if (j.kind == coord::JobKind::kTrain) {
        if (worker) *worker = j.worker;
        if (job) *job = j.id;
        return true;
      }
  } catch (const std::exception&) {
  }
  return false;
}

int done_trainers(const std::string& db) {
  if (!std::filesystem::exists(db)) return 0;
  try {
    int n = 0;
    for (const auto& j : open_ledger(db)->jobs_in_state(coord::JobState::kDone))
      n += j.kind == coord::JobKind::kTrain;
    return n;
  } catch (const std::exception&) {
    return 0;
  }
}

TEST(Orchestrator, TinyCampaignCompletesWithTwoWorkersAndOneResultPerJob) {
  const std::string dir = e2e::fresh_dir("run");
  Process run({"run", e2e::kTiny, "--workers", "2", "--out", dir, "--domain", kDomains.arg(0),
               "--lease", "10"},
              dir + "/run.log");
  ASSERT_EQ(run.wait(240), 0) << run.log();
  expect_complete(dir + "/ledger.sqlite");
  auto ledger = open_ledger(dir + "/ledger.sqlite");
  EXPECT_EQ(ledger->results(coord::JobKind::kTrain).size(), 8u);
  EXPECT_TRUE(std::filesystem::exists(dir + "/report/index.html"));
  EXPECT_NE(run.log().find("Table 1"), std::string::npos) << run.log();
}

TEST(Orchestrator, KilledWorkerMidTrainingHandsItsJobToAnotherWorker) {
  const std::string dir = e2e::fresh_dir("killworker");
  const std::string db = dir + "/ledger.sqlite";
  Process coord(e2e::coordinator_args(db, kDomains.arg(1), e2e::kTiny, "4"), dir + "/coord.log");
  Process a(worker_args(kDomains.arg(1), dir + "/cache-a"), dir + "/a.log");
  Process b(worker_args(kDomains.arg(1), dir + "/cache-b"), dir + "/b.log");
  std::string victim, job;
  ASSERT_TRUE(eventually(120, [&] { return some_trainer_running(db, &victim, &job); }))
      << coord.log();
  const std::string pid_a = ":" + std::to_string(a.pid()), pid_b = ":" + std::to_string(b.pid());
  const bool is_a = victim.size() > pid_a.size() &&
                    victim.compare(victim.size() - pid_a.size(), pid_a.size(), pid_a) == 0;
  (is_a ? a : b).kill9();
  ASSERT_EQ(coord.wait(240), 0) << coord.log();
  expect_complete(db);
  auto ledger = open_ledger(db);
  const auto rec = ledger->job(job);
  ASSERT_TRUE(rec);
  EXPECT_GE(rec->attempt, 2) << "the killed worker's job was not re-assigned";
  EXPECT_NE(rec->worker, victim);
  EXPECT_EQ(ledger->counts().duplicates, 0);
}

TEST(Orchestrator, KilledCoordinatorResumesFromTheLedgerWithoutRerunningFinishedJobs) {
  const std::string dir = e2e::fresh_dir("killcoord");
  const std::string db = dir + "/ledger.sqlite";
  const std::vector<std::string> cargs =
      e2e::coordinator_args(db, kDomains.arg(2), e2e::kTiny, "6");
  auto coord = std::make_unique<Process>(cargs, dir + "/coord1.log");
  Process a(worker_args(kDomains.arg(2), dir + "/cache-a"), dir + "/a.log");
  Process b(worker_args(kDomains.arg(2), dir + "/cache-b"), dir + "/b.log");
  ASSERT_TRUE(eventually(180, [&] { return done_trainers(db) >= 1; })) << coord->log();
  coord->kill9();
  std::map<std::string, std::pair<int, double>> before;  // job -> (attempt, committed)
  {
    auto ledger = open_ledger(db);
    for (const auto& r : ledger->results()) before[r.job] = {r.attempt, r.committed};
  }
  ASSERT_FALSE(before.empty());
  Process coord2(cargs, dir + "/coord2.log");
  ASSERT_EQ(coord2.wait(240), 0) << coord2.log();
  expect_complete(db);
  auto ledger = open_ledger(db);
  for (const auto& [job, ac] : before) {
    const auto r = ledger->result(job);
    ASSERT_TRUE(r) << job;
    EXPECT_EQ(r->attempt, ac.first) << job << " ran again";
    EXPECT_DOUBLE_EQ(r->committed, ac.second) << job << " was re-committed";
  }
  EXPECT_NE(coord2.log().find("resuming"), std::string::npos) << coord2.log();
}

TEST(Orchestrator, AResultFinishedWhileTheCoordinatorIsDownIsDeliveredWhenItIsBack) {
  const std::string dir = e2e::fresh_dir("outbox");
  const std::string db = dir + "/ledger.sqlite";
  const std::vector<std::string> cargs =
      e2e::coordinator_args(db, kDomains.arg(4), e2e::kTiny, "60");
  auto coord = std::make_unique<Process>(cargs, dir + "/coord1.log");
  Process w(worker_args(kDomains.arg(4), dir + "/cache"), dir + "/w.log");
  std::string worker, job;
  ASSERT_TRUE(eventually(120, [&] { return some_trainer_running(db, &worker, &job); }))
      << coord->log();
  coord->kill9();
  // The worker finishes the job with nobody listening and keeps the result.
  ASSERT_TRUE(eventually(120, [&] {
    return w.log().find("job " + job + " attempt 1 finished") != std::string::npos;
  })) << w.log();
  EXPECT_TRUE(open_ledger(db)->results(coord::JobKind::kTrain).empty());
  Process coord2(cargs, dir + "/coord2.log");
  ASSERT_EQ(coord2.wait(240), 0) << coord2.log();
  expect_complete(db);
  const auto r = open_ledger(db)->result(job);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->attempt, 1)
      << "the result finished while the coordinator was down was not the one kept";
  EXPECT_EQ(r->worker, worker);
}

TEST(Orchestrator, AReassignedTrainerResumesFromItsCheckpointOnTheSameHost) {
  const std::string dir = e2e::fresh_dir("resume");
  const std::string db = dir + "/ledger.sqlite", cache = dir + "/cache";
  const std::string campaign = std::string(TOM_SOURCE_DIR) + "/tests/data/resume.toml";
  Process coord(e2e::coordinator_args(db, kDomains.arg(5), campaign, "5"), dir + "/coord.log");
  auto a = std::make_unique<Process>(worker_args(kDomains.arg(5), cache), dir + "/a.log");
  std::string worker, job;
  ASSERT_TRUE(eventually(120, [&] { return some_trainer_running(db, &worker, &job); }))
      << coord.log();
  // Kill the worker once a checkpoint (after at least one epoch) is on disk.
  const std::string ckpt = cache + "/checkpoints/" + job + "/checkpoint.pt";
  ASSERT_TRUE(eventually(120, [&] { return std::filesystem::exists(ckpt); })) << a->log();
  a->kill9();
  // A new worker process on the same host (same cache) takes the job over.
  Process b(worker_args(kDomains.arg(5), cache), dir + "/b.log");
  ASSERT_EQ(coord.wait(240), 0) << coord.log() << b.log();
  expect_complete(db);
  const auto r = open_ledger(db)->result(job);
  ASSERT_TRUE(r);
  EXPECT_GE(r->attempt, 2);
  EXPECT_GE(r->payload.at("train").value("resumed_from_epoch", 0), 1)
      << r->payload.at("train").dump();
  EXPECT_EQ(r->payload.at("train").value("epochs_run", 0), 6);
  // The result records every setting the run used, defaults the campaign
  // file leaves out included.
  const auto& settings = r->payload.at("train").at("settings");
  EXPECT_EQ(settings.at("patience"), 6) << settings.dump();
  EXPECT_EQ(settings.at("gamma"), sps::TrainSettings{}.gamma) << settings.dump();
  EXPECT_EQ(settings.at("distractors"), "any-free") << settings.dump();
  EXPECT_EQ(r->payload.at("train").at("build"), workers::version());
}

TEST(Orchestrator, BadCampaignFilesExitWithCodeTwoAndNameFileAndLine) {
  const std::string dir = e2e::fresh_dir("badcampaign");
  struct Case {
    std::string text, says;
  } cases[] = {
      {"name = \"x\"\n[grid]\nmaps = [5]\nlr = [0.001]\nseed = [1]\narch = [\"bel\"]\nbogus = 1\n",
       ":7"},
      {"name = \"x\"\n[grid]\nmaps = [5]\nlr = [-0.001]\nseed = [1]\narch = [\"bel\"]\n", ":4"},
      {"name = \"x\"\n[grid]\nmaps = []\nlr = [0.001]\nseed = [1]\narch = [\"bel\"]\n", ":3"},
      {"name = \"x\"\n[grid]\nmaps = [5, 5]\nlr = [0.001]\nseed = [1]\narch = [\"bel\"]\n", ":3"},
      {"name = \"x\"\n[grid]\nmaps = \"five\"\nlr = [0.001]\nseed = [1]\narch = [\"bel\"]\n", ":3"},
  };
  int i = 0;
  for (const Case& c : cases) {
    const std::string path = dir + "/bad" + std::to_string(i++) + ".toml";
    std::ofstream(path) << c.text;
    Process run({"run", path, "--out", dir + "/out", "--domain", kDomains.arg(3)},
                dir + "/bad.log");
    EXPECT_EQ(run.wait(30), 2) << c.text;
  }
  const std::string log =
      Process({"run", dir + "/missing.toml", "--domain", kDomains.arg(3)}, dir + "/missing.log")
                  .wait(30) == 2
          ? "ok"
          : "fail";
  EXPECT_EQ(log, "ok");
  const std::string all = e2e::slurp(dir + "/bad.log");
  for (int k = 0; k < 5; ++k)
    EXPECT_NE(all.find("bad" + std::to_string(k) + ".toml" + cases[k].says), std::string::npos)
        << all;
}

}  // namespace
}  // namespace tom
