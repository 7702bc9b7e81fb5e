#include "coordinator/ledger/ledger.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <string>
#include <thread>

#include <gtest/gtest.h>
#include <sqlite3.h>

#include "sim/base/error.h"
#include "sim/dataset.h"
#include "tests/support/files.h"

namespace tom::coord {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

Campaign tiny(const std::string& extra = "") {
  return parse_campaign(R"(name = "tiny"
[grid]
maps = [5]
lr = [0.001]
seed = [1, 2]
arch = ["bel"]
)" + extra,
                        "tiny.toml");
}

class LedgerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::fresh_dir("ledger_" + test::current_test_name());
    path_ = (dir_ / "campaign.db").string();
    campaign_ = tiny();
    jobs_ = expand_jobs(campaign_);  // test set, train set, trainer seed 1, trainer seed 2
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::unique_ptr<Ledger> open() {
    return Ledger::open(path_, campaign_.canonical(), [this] { return clock_; });
  }
  const std::string& id(size_t i) const { return jobs_[i].id; }

  // Runs job `i` to completion on `worker`; returns the outcome.
  RecordOutcome run(Ledger& l, size_t i, const std::string& worker = "w1") {
    auto a = l.assign(id(i), worker, 30);
    EXPECT_TRUE(a.has_value());
    if (!a) return RecordOutcome::kStale;
    EXPECT_TRUE(l.mark_running(id(i), a->attempt, worker, 30));
    return l.record_result(id(i), a->attempt, worker, json{{"job", i}});
  }

  fs::path dir_;
  std::string path_;
  Campaign campaign_;
  std::vector<Job> jobs_;
  double clock_ = 1000.0;
};

TEST_F(LedgerTest, CreatesAFreshLedgerAndResumesItWithTheSameSpec) {
  {
    auto l = open();
    EXPECT_TRUE(l->created());
    EXPECT_EQ(l->spec_hash(), campaign_.hash());
    EXPECT_EQ(l->insert_jobs(jobs_), 4);
  }
  auto l = open();
  EXPECT_FALSE(l->created());
  EXPECT_EQ(l->spec(), campaign_.canonical());
  EXPECT_EQ(l->jobs().size(), 4u);
  auto e = Ledger::open_existing(path_);
  EXPECT_EQ(e->spec_hash(), campaign_.hash());
}

TEST_F(LedgerTest, ANewLedgerAppearsOnlyWholeSoAReaderNeverFindsItEmpty) {
  // A reader opening the path the moment it exists (status, a test waiting
  // for the coordinator) found an empty file (CI, 2026-12-23).
  constexpr int kRounds = 20;
  auto path_of = [&](int round) { return (dir_ / ("r" + std::to_string(round) + ".db")).string(); };
  std::atomic<int> round{0}, seen{0}, refused{0};
  std::string first_refusal;
  std::thread reader([&] {
    for (int r; (r = round.load()) < kRounds;) {
      if (!fs::exists(path_of(r))) continue;
      try {
        (void)Ledger::open_existing(path_of(r))->spec_hash();
        ++seen;
      } catch (const std::exception& e) {
        if (refused++ == 0) first_refusal = e.what();
      }
    }
  });
  for (int r = 0; r < kRounds; ++r) {
    EXPECT_TRUE(Ledger::open(path_of(r), campaign_.canonical())->created());
    round = r + 1;
  }
  reader.join();
  EXPECT_EQ(refused.load(), 0) << first_refusal;
  EXPECT_GT(seen.load(), 0);
  // Nothing of the creation is left beside the ledgers.
  for (const auto& e : fs::directory_iterator(dir_))
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << e.path();
}

TEST_F(LedgerTest, ALockOnAFreshRelativePathIsHeldOnceByItsProcessAndRefusedToAnother) {
  // 'run --db fresh.sqlite' in an empty folder locks, creates the ledger, then
  // its coordinator locks again: it refused itself (issue 28).
  const fs::path fresh = dir_ / "fresh";
  fs::create_directories(fresh);
  const fs::path before = fs::current_path();
  fs::current_path(fresh);
  struct Back {
    fs::path to;
    ~Back() { fs::current_path(to); }
  } back{before};
  auto first = LedgerLock::acquire("fresh.sqlite");
  { auto l = Ledger::open("fresh.sqlite", campaign_.canonical()); }
  ASSERT_TRUE(fs::exists("fresh.sqlite"));
  std::shared_ptr<LedgerLock> again;
  ASSERT_NO_THROW(again = LedgerLock::acquire("fresh.sqlite"));
  EXPECT_EQ(again, first);
  // Every name of the same ledger finds the same lock.
  EXPECT_EQ(LedgerLock::acquire("./fresh.sqlite"), first);
  EXPECT_EQ(LedgerLock::acquire((fresh / "fresh.sqlite").string()), first);
  EXPECT_EQ(LedgerLock::acquire("../fresh/fresh.sqlite"), first);
  // The lock is really held: another open file description of it cannot take
  // it (a forked child shares this process's descriptions, so it tries its own,
  // as another coordinator would); released, it can.
  auto other_process_locks = [&]() -> int {
    const pid_t child = fork();
    if (child == 0) {
      const int fd = ::open("fresh.sqlite.lock", O_RDWR | O_CLOEXEC);
      _exit(fd < 0 ? 4 : ::flock(fd, LOCK_EX | LOCK_NB) == 0 ? 0 : 3);
    }
    int status = 0;
    if (child < 0 || waitpid(child, &status, 0) != child || !WIFEXITED(status)) return -1;
    return WEXITSTATUS(status);
  };
  EXPECT_EQ(other_process_locks(), 3);
  first.reset();
  again.reset();
  EXPECT_EQ(other_process_locks(), 0);
}

TEST_F(LedgerTest, ASymlinkLoopAsTheLedgerIsReportedAsALoopNotAsAMissingFile) {
  const std::string loop = (dir_ / "loop.sqlite").string();
  fs::create_symlink(loop, loop);
  const std::string why = "too many levels of symbolic links";
  auto message = [](const std::function<void()>& f) -> std::string {
    try {
      f();
    } catch (const InputError& e) {
      return e.what();
    }
    return "(no InputError)";
  };
  EXPECT_EQ(message([&] { Ledger::open_existing(loop); }),
            loop + ": cannot open the ledger: " + why);  // status, report, retry
  EXPECT_EQ(message([&] { Ledger::open(loop, campaign_.canonical()); }),
            loop + ": cannot open the ledger: " + why);  // run, coordinator
  EXPECT_EQ(message([&] { LedgerLock::acquire(loop); }),
            loop + ": cannot create the ledger there (" + why + ")");
  EXPECT_FALSE(fs::exists(loop + ".lock")) << "a lock file was left for a path that is no ledger";
  EXPECT_NE(message([&] {
              Ledger::open_existing((dir_ / "none.sqlite").string());
            }).find("no such ledger file"),
            std::string::npos);
}

TEST_F(LedgerTest, RefusesAChangedSpecAndNamesTheChange) {
  open();
  const Campaign changed = tiny("min_history = [0, 2]\n[training]\nl1 = 0.01\n");
  try {
    Ledger::open(path_, changed.canonical());
    FAIL() << "a changed spec was accepted";
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(msg.find('\n'), std::string::npos);
    EXPECT_NE(msg.find(path_ + ": ledger holds campaign 'tiny' with a different spec; changed: "),
              std::string::npos)
        << msg;
    EXPECT_NE(msg.find("grid.min_history: (absent) -> [0,2]"), std::string::npos) << msg;
    EXPECT_NE(msg.find("training.l1: (absent) -> 0.01"), std::string::npos) << msg;
  }
}

TEST_F(LedgerTest, RefusesAFileThatIsNotALedger) {
  std::ofstream(path_) << "this is not a database, just some text that is long enough to read";
  EXPECT_THROW(Ledger::open(path_, campaign_.canonical()), InputError);
  EXPECT_THROW(Ledger::open_existing((dir_ / "absent.db").string()), InputError);
}

TEST_F(LedgerTest, InsertsJobsIdempotentlyWithoutRenumbering) {
  auto l = open();
  EXPECT_EQ(l->insert_jobs({jobs_[0], jobs_[1]}), 2);
  EXPECT_EQ(l->insert_jobs(jobs_), 2);
  EXPECT_EQ(l->insert_jobs(jobs_), 0);
  const auto all = l->jobs();
  ASSERT_EQ(all.size(), 4u);
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(all[i].id, id(i));
    EXPECT_EQ(all[i].seq, static_cast<int64_t>(i + 1));
    EXPECT_EQ(all[i].state, JobState::kPending);
    EXPECT_EQ(all[i].attempt, 0);
    EXPECT_EQ(all[i].descriptor, jobs_[i].descriptor);
    EXPECT_EQ(all[i].deps, jobs_[i].deps);
  }
}

TEST_F(LedgerTest, RejectsJobsWithUnknownDepsOrAMismatchedId) {
  auto l = open();
  EXPECT_THROW(l->insert_jobs({jobs_[2]}), InputError);  // its datasets are not in
  Job bad = jobs_[0];
  bad.descriptor["maps"] = 99;  // id no longer matches
  EXPECT_THROW(l->insert_jobs({bad}), InputError);
  EXPECT_EQ(l->jobs().size(), 0u) << "a failed insert leaves nothing behind";
}

TEST_F(LedgerTest, ReadyJobsWaitForTheirDependenciesInSeqOrder) {
  auto l = open();
  l->insert_jobs(jobs_);
  EXPECT_EQ(l->ready_jobs(), (std::vector<std::string>{id(0), id(1)}));
  EXPECT_EQ(l->ready_jobs(1), (std::vector<std::string>{id(0)}));
  EXPECT_FALSE(l->assign(id(2), "w1", 30).has_value()) << "a trainer before its datasets";
  EXPECT_EQ(run(*l, 1), RecordOutcome::kAccepted);
  EXPECT_EQ(l->ready_jobs(), (std::vector<std::string>{id(0)})) << "still needs the test set";
  EXPECT_EQ(run(*l, 0), RecordOutcome::kAccepted);
  EXPECT_EQ(l->ready_jobs(), (std::vector<std::string>{id(2), id(3)}));
}

TEST_F(LedgerTest, ReadyJobsCanBeAskedForGivenKindsOnly) {
  auto l = open();
  l->insert_jobs(jobs_);
  EXPECT_TRUE(l->ready_jobs(SIZE_MAX, {JobKind::kTrain}).empty());
  EXPECT_EQ(l->ready_jobs(SIZE_MAX, {JobKind::kPlan, JobKind::kBound}),
            (std::vector<std::string>{id(0), id(1)}));
  EXPECT_EQ(l->ready_jobs(1, {JobKind::kPlan}), (std::vector<std::string>{id(0)}));
  EXPECT_EQ(run(*l, 0), RecordOutcome::kAccepted);
  EXPECT_EQ(run(*l, 1), RecordOutcome::kAccepted);
  EXPECT_TRUE(l->ready_jobs(SIZE_MAX, {JobKind::kPlan, JobKind::kBound}).empty());
  EXPECT_EQ(l->ready_jobs(SIZE_MAX, {JobKind::kTrain}), (std::vector<std::string>{id(2), id(3)}));
}

TEST_F(LedgerTest, AssignRunAndRecordMakeAJobDone) {
  auto l = open();
  l->insert_jobs(jobs_);
  auto a = l->assign(id(0), "w1", 30);
  ASSERT_TRUE(a);
  EXPECT_EQ(a->attempt, 1);
  EXPECT_DOUBLE_EQ(a->lease_deadline, 1030);
  EXPECT_FALSE(l->assign(id(0), "w2", 30)) << "assigned twice";
  EXPECT_EQ(l->job(id(0))->state, JobState::kAssigned);
  EXPECT_FALSE(l->mark_running(id(0), 1, "w2", 30)) << "wrong worker";
  EXPECT_FALSE(l->mark_running(id(0), 2, "w1", 30)) << "wrong attempt";
  clock_ = 1010;
  EXPECT_TRUE(l->mark_running(id(0), 1, "w1", 30));
  EXPECT_EQ(l->job(id(0))->state, JobState::kRunning);
  EXPECT_DOUBLE_EQ(l->job(id(0))->lease_deadline, 1040);
  clock_ = 1020;
  EXPECT_TRUE(l->renew_lease(id(0), 1, "w1", 30));
  EXPECT_DOUBLE_EQ(l->job(id(0))->lease_deadline, 1050);
  EXPECT_EQ(l->record_result(id(0), 1, "w1", json{{"bytes", 12}}), RecordOutcome::kAccepted);
  const auto j = l->job(id(0));
  EXPECT_EQ(j->state, JobState::kDone);
  EXPECT_DOUBLE_EQ(j->finished, 1020);
  EXPECT_FALSE(l->renew_lease(id(0), 1, "w1", 30)) << "no lease on a done job";
  const auto r = l->result(id(0));
  ASSERT_TRUE(r);
  EXPECT_EQ(r->payload, json({{"bytes", 12}}));
  EXPECT_EQ(r->attempt, 1);
  EXPECT_EQ(r->worker, "w1");
  EXPECT_EQ(r->kind, JobKind::kPlan);
  EXPECT_EQ(r->descriptor, jobs_[0].descriptor);
}

TEST_F(LedgerTest, AnExpiredLeaseReturnsTheJobToPendingAndTheNextAttemptIsNumberedOnward) {
  auto l = open();
  l->insert_jobs(jobs_);
  ASSERT_TRUE(l->assign(id(0), "w1", 30));
  clock_ = 1029;
  EXPECT_TRUE(l->expire_leases(3).empty());
  clock_ = 1031;
  EXPECT_EQ(l->expire_leases(3), (std::vector<std::string>{id(0)}));
  auto j = l->job(id(0));
  EXPECT_EQ(j->state, JobState::kPending);
  EXPECT_EQ(j->attempt, 1);
  EXPECT_NE(j->error.find("lease expired on attempt 1"), std::string::npos);
  auto a = l->assign(id(0), "w2", 30);
  ASSERT_TRUE(a);
  EXPECT_EQ(a->attempt, 2);
  EXPECT_FALSE(l->renew_lease(id(0), 1, "w1", 30)) << "the abandoned attempt has no lease";
  EXPECT_EQ(l->events(10, EventKind::kLeaseExpired).size(), 1u);
}

TEST_F(LedgerTest, AJobFailsForGoodAtTheAttemptLimit) {
  auto l = open();
  l->insert_jobs(jobs_);
  auto a = l->assign(id(0), "w1", 30);
  EXPECT_EQ(l->fail(id(0), a->attempt, "w1", "disk full", 2), FailOutcome::kRetry);
  EXPECT_EQ(l->job(id(0))->state, JobState::kPending);
  EXPECT_EQ(l->job(id(0))->error, "disk full");
  EXPECT_EQ(l->fail(id(0), a->attempt, "w1", "again", 2), FailOutcome::kIgnored) << "not open";
  a = l->assign(id(0), "w2", 30);
  EXPECT_EQ(a->attempt, 2);
  EXPECT_EQ(l->fail(id(0), 2, "w1", "wrong worker", 2), FailOutcome::kIgnored);
  EXPECT_EQ(l->fail(id(0), 2, "w2", "disk still full", 2), FailOutcome::kFailed);
  EXPECT_EQ(l->job(id(0))->state, JobState::kFailed);
  EXPECT_FALSE(l->assign(id(0), "w3", 30));
  EXPECT_TRUE(l->ready_jobs() == std::vector<std::string>{id(1)});
}

TEST_F(LedgerTest, LostAttemptsUseNoAttemptButAJobLostAgainAndAgainFailsAsLostNTimes) {
  auto l = open();
  l->insert_jobs(jobs_);
  // Lost twice, failed once: still one attempt left of two.
  ASSERT_TRUE(l->assign(id(0), "w1", 30));
  EXPECT_EQ(l->release_worker("w1", 3).size(), 1u);
  ASSERT_TRUE(l->assign(id(0), "w2", 30));
  clock_ += 31;
  EXPECT_EQ(l->expire_leases(3).size(), 1u);
  EXPECT_EQ(l->job(id(0))->state, JobState::kPending);
  EXPECT_NE(l->job(id(0))->error.find("lost 2 time(s), no attempt used"), std::string::npos)
      << l->job(id(0))->error;
  auto a = l->assign(id(0), "w3", 30);
  ASSERT_TRUE(a);
  EXPECT_EQ(a->attempt, 3);
  EXPECT_EQ(l->fail(id(0), 3, "w3", "bad input", 2), FailOutcome::kRetry)
      << "two lost attempts and one failure is one failure";
  // The third loss ends it.
  ASSERT_TRUE(l->assign(id(0), "w4", 30));
  EXPECT_EQ(l->release_worker("w4", 3).size(), 1u);
  EXPECT_EQ(l->job(id(0))->state, JobState::kFailed);
  EXPECT_EQ(l->job(id(0))->error.rfind("lost 3 times", 0), 0u) << l->job(id(0))->error;
}

TEST_F(LedgerTest, AnInterruptedJobIsNeitherAnAttemptNorLost) {
  auto l = open();
  l->insert_jobs(jobs_);
  for (int i = 0; i < 5; ++i) {
    ASSERT_TRUE(l->assign(id(0), "w1", 30));
    EXPECT_EQ(l->release_interrupted().size(), 1u);
  }
  EXPECT_EQ(l->job(id(0))->state, JobState::kPending);
  ASSERT_TRUE(l->assign(id(0), "w1", 30));
  EXPECT_EQ(l->release_worker("w1", 1).size(), 1u);
  EXPECT_EQ(l->job(id(0))->state, JobState::kFailed) << "the first real loss, at a limit of 1";
}

TEST_F(LedgerTest, RetryPutsFailedJobsBackAndKeepsEveryAttemptsStory) {
  auto l = open();
  l->insert_jobs(jobs_);
  auto a = l->assign(id(0), "w1", 30);
  EXPECT_EQ(l->fail(id(0), a->attempt, "w1", "disk full", 1), FailOutcome::kFailed);
  EXPECT_THROW(l->retry({"no-such-job"}), InputError);
  RetryReport r = l->retry({});
  EXPECT_EQ(r.retried, (std::vector<std::string>{id(0)}));
  EXPECT_EQ(l->job(id(0))->state, JobState::kPending);
  a = l->assign(id(0), "w1", 30);
  EXPECT_EQ(a->attempt, 2) << "attempt numbers go on";
  EXPECT_EQ(l->fail(id(0), 2, "w1", "disk still full", 2), FailOutcome::kRetry)
      << "failures before the retry no longer count";
  r = l->retry({id(0), id(1)});
  EXPECT_TRUE(r.retried.empty());
  EXPECT_EQ(r.not_failed.size(), 2u);
  EXPECT_EQ(l->events(10, EventKind::kRetried).size(), 1u);
  EXPECT_NE(l->events(10, EventKind::kRetried)[0].message.find("disk full"), std::string::npos);
}

TEST_F(LedgerTest, ResultsAfterACursorAreEachCommittedResultOnceInCommitOrderOfOneKind) {
  auto l = open();
  l->insert_jobs(jobs_);  // test set, train set, trainer seed 1, trainer seed 2
  int64_t cursor = 0;
  EXPECT_TRUE(l->results_after(JobKind::kTrain, &cursor).empty());
  EXPECT_EQ(cursor, 0);
  run(*l, 0);
  run(*l, 1);
  EXPECT_TRUE(l->results_after(JobKind::kTrain, &cursor).empty());  // planner results only
  run(*l, 3);  // seed 2 before seed 1: commit order, not job order
  run(*l, 2);
  const auto first = l->results_after(JobKind::kTrain, &cursor);
  ASSERT_EQ(first.size(), 2u);
  EXPECT_EQ(first[0].job, id(3));
  EXPECT_EQ(first[1].job, id(2));
  EXPECT_EQ(first[1].payload, json({{"job", 2}}));
  // A later result of a done job is dropped, so nothing new follows.
  EXPECT_TRUE(l->results_after(JobKind::kTrain, &cursor).empty());
  int64_t from_start = 0;
  EXPECT_EQ(l->results_after(JobKind::kPlan, &from_start).size(), 2u);
}

TEST_F(LedgerTest, TheFirstFinishedAttemptWinsAndLaterResultsAreDroppedAndCounted) {
  auto l = open();
  l->insert_jobs(jobs_);
  ASSERT_TRUE(l->assign(id(0), "w1", 30));
  clock_ = 1100;
  l->expire_leases(0);
  ASSERT_TRUE(l->assign(id(0), "w2", 30));
  // The abandoned attempt 1 finishes first: no other attempt has, so it wins.
  EXPECT_EQ(l->record_result(id(0), 1, "w1", json{{"from", 1}}), RecordOutcome::kAccepted);
  EXPECT_EQ(l->record_result(id(0), 2, "w2", json{{"from", 2}}), RecordOutcome::kDuplicate);
  EXPECT_EQ(l->record_result(id(0), 1, "w1", json{{"from", 1}}), RecordOutcome::kDuplicate);
  const auto j = l->job(id(0));
  EXPECT_EQ(j->state, JobState::kDone);
  EXPECT_EQ(j->duplicates, 2);
  EXPECT_EQ(j->attempt, 2) << "attempt numbers are never reused";
  EXPECT_EQ(l->result(id(0))->payload, json({{"from", 1}}));
  EXPECT_EQ(l->results().size(), 1u);
  const auto c = l->counts();
  EXPECT_EQ(c.results, 1);
  EXPECT_EQ(c.duplicates, 2);
  EXPECT_EQ(l->events(10, EventKind::kDuplicateResult).size(), 2u);
}

TEST_F(LedgerTest, RejectsUnknownStaleAndNonFiniteResultsAndLogsThem) {
  auto l = open();
  l->insert_jobs(jobs_);
  ASSERT_TRUE(l->assign(id(0), "w1", 30));
  EXPECT_EQ(l->record_result("0123456789abcdef", 1, "w1", json::object()),
            RecordOutcome::kUnknownJob);
  EXPECT_EQ(l->record_result(id(0), 2, "w1", json::object()), RecordOutcome::kStale)
      << "future attempt";
  EXPECT_EQ(l->record_result(id(0), 0, "w1", json::object()), RecordOutcome::kStale);
  EXPECT_EQ(l->record_result(id(0), 1, "intruder", json::object()), RecordOutcome::kStale);
  EXPECT_EQ(l->record_result(id(1), 1, "w1", json::object()), RecordOutcome::kStale)
      << "never assigned";
  EXPECT_EQ(l->record_result(id(0), 1, "w1", json{{"acc", std::nan("")}}), RecordOutcome::kInvalid);
  EXPECT_EQ(l->record_result(id(0), 1, "w1",
                             json{{"c", {{"acc", std::numeric_limits<double>::infinity()}}}}),
            RecordOutcome::kInvalid);
  EXPECT_EQ(l->record_result(id(0), 1, "w1", json::array()), RecordOutcome::kInvalid);
  EXPECT_EQ(l->job(id(0))->state, JobState::kAssigned) << "nothing above touched the job";
  EXPECT_EQ(l->counts().results, 0);
  EXPECT_EQ(l->counts().rejected, 8);
  const auto ev = l->events(100, EventKind::kRejectedResult);
  ASSERT_EQ(ev.size(), 8u);
  EXPECT_NE(ev[0].message.find("unknown_job"), std::string::npos);
  EXPECT_EQ(ev[0].job, "0123456789abcdef");
  EXPECT_NE(ev[5].message.find("non-finite"), std::string::npos);
  EXPECT_EQ(l->record_result(id(0), 1, "w1", json{{"acc", 0.5}}), RecordOutcome::kAccepted);
}

TEST_F(LedgerTest, LosingAWorkerReturnsItsJobsToPending) {
  auto l = open();
  l->insert_jobs(jobs_);
  ASSERT_TRUE(l->assign(id(0), "w1", 30));
  ASSERT_TRUE(l->assign(id(1), "w2", 30));
  EXPECT_EQ(l->release_worker("w1", 0), (std::vector<std::string>{id(0)}));
  EXPECT_EQ(l->job(id(0))->state, JobState::kPending);
  EXPECT_EQ(l->job(id(1))->state, JobState::kAssigned);
  EXPECT_EQ(l->events(10, EventKind::kLeaseReleased).size(), 1u);
}

TEST_F(LedgerTest, JobsHandedBackComeBeforeJobsNeverStarted) {
  auto l = open();
  l->insert_jobs(jobs_);
  ASSERT_EQ(run(*l, 0), RecordOutcome::kAccepted);
  ASSERT_EQ(run(*l, 1), RecordOutcome::kAccepted);
  // Trainer 3 (seq after trainer 2) starts on w1, which is then lost.
  ASSERT_TRUE(l->assign(id(3), "w1", 30));
  EXPECT_EQ(l->ready_jobs(), (std::vector<std::string>{id(2)}));
  ASSERT_EQ(l->release_worker("w1", 0), (std::vector<std::string>{id(3)}));
  EXPECT_EQ(l->ready_jobs(), (std::vector<std::string>{id(3), id(2)}));
  EXPECT_EQ(l->ready_jobs(1), (std::vector<std::string>{id(3)}))
      << "one free slot: the returned job";
  // The same for a lease that expired: trainer 3 runs again, its lease runs out.
  ASSERT_TRUE(l->assign(id(3), "w2", 30));
  EXPECT_EQ(l->ready_jobs(), (std::vector<std::string>{id(2)}));
  clock_ += 31;
  ASSERT_EQ(l->expire_leases(0), (std::vector<std::string>{id(3)}));
  EXPECT_EQ(l->ready_jobs(), (std::vector<std::string>{id(3), id(2)}));
}

TEST_F(LedgerTest, RenewsEveryOpenLeaseForARestartedCoordinator) {
  auto l = open();
  l->insert_jobs(jobs_);
  ASSERT_TRUE(l->assign(id(0), "w1", 30));
  run(*l, 1);
  clock_ = 5000;
  EXPECT_EQ(l->renew_all_leases(60), 1);
  EXPECT_DOUBLE_EQ(l->job(id(0))->lease_deadline, 5060);
  EXPECT_TRUE(l->expire_leases(0).empty());
}

TEST_F(LedgerTest, StoresDatasetChunksInAnyOrderAndVerifiesTheWhole) {
  auto l = open();
  l->insert_jobs(jobs_);
  std::vector<uint8_t> bytes(1000);
  for (size_t i = 0; i < bytes.size(); ++i) bytes[i] = static_cast<uint8_t>(i * 7);
  const std::string hash = sim::hex64(sim::fnv1a64(bytes.data(), bytes.size()));
  auto chunk = [&](int i) {
    const size_t lo = static_cast<size_t>(i) * 400, hi = std::min(bytes.size(), lo + 400);
    return l->store_dataset_chunk(id(1), hash, 1000, 3, i, bytes.data() + lo, hi - lo);
  };
  EXPECT_EQ(chunk(2), ChunkOutcome::kStored);
  EXPECT_EQ(chunk(0), ChunkOutcome::kStored);
  EXPECT_EQ(chunk(0), ChunkOutcome::kDuplicate);
  EXPECT_FALSE(l->load_dataset(id(1))) << "incomplete";
  EXPECT_EQ(l->dataset_info(id(1))->chunks_stored, 2);
  EXPECT_EQ(chunk(1), ChunkOutcome::kComplete);
  EXPECT_EQ(chunk(1), ChunkOutcome::kDuplicate);
  EXPECT_EQ(*l->load_dataset(id(1)), bytes);
  EXPECT_EQ(l->dataset_chunk(id(1), 2)->size(), 200u);
  const auto info = l->dataset_info(id(1));
  EXPECT_TRUE(info->complete);
  EXPECT_EQ(info->content_hash, hash);
  EXPECT_EQ(info->total_size, 1000);
  EXPECT_EQ(l->datasets().size(), 1u);
}

TEST_F(LedgerTest, DropsADatasetWhoseHashDoesNotVerifyAndRejectsForeignChunks) {
  auto l = open();
  l->insert_jobs(jobs_);
  const std::vector<uint8_t> a(10, 1), b(10, 2);
  EXPECT_EQ(l->store_dataset_chunk(id(0), "0000000000000000", 20, 2, 0, a.data(), a.size()),
            ChunkOutcome::kStored);
  EXPECT_EQ(l->store_dataset_chunk(id(0), "0000000000000000", 20, 2, 1, b.data(), b.size()),
            ChunkOutcome::kCorrupt);
  EXPECT_EQ(l->dataset_info(id(0))->chunks_stored, 0);
  EXPECT_FALSE(l->dataset_info(id(0))->complete);
  EXPECT_EQ(l->events(10, EventKind::kDatasetCorrupt).size(), 1u);
  // Unknown dataset, a trainer's id, a bad index, and bytes that differ.
  EXPECT_EQ(l->store_dataset_chunk("feedfeedfeedfeed", "x", 10, 1, 0, a.data(), a.size()),
            ChunkOutcome::kUnknownDataset);
  EXPECT_EQ(l->store_dataset_chunk(id(2), "x", 10, 1, 0, a.data(), a.size()),
            ChunkOutcome::kUnknownDataset);
  EXPECT_EQ(l->store_dataset_chunk(id(0), "x", 10, 1, 1, a.data(), a.size()),
            ChunkOutcome::kConflict);
  EXPECT_EQ(l->store_dataset_chunk(id(0), "h", 20, 2, 0, a.data(), a.size()),
            ChunkOutcome::kStored);
  EXPECT_EQ(l->store_dataset_chunk(id(0), "h", 20, 2, 0, b.data(), b.size()),
            ChunkOutcome::kConflict);
  EXPECT_EQ(l->store_dataset_chunk(id(0), "other", 20, 2, 1, b.data(), b.size()),
            ChunkOutcome::kConflict);
  EXPECT_EQ(l->counts().rejected, 5);
}

TEST_F(LedgerTest, CountsJobsPerStateAndKind) {
  auto l = open();
  l->insert_jobs(jobs_);
  run(*l, 0);
  run(*l, 1);
  ASSERT_TRUE(l->assign(id(2), "w1", 30));
  const auto c = l->counts();
  EXPECT_EQ(c.total, 4);
  EXPECT_EQ(c.by_state.at(JobState::kDone), 2);
  EXPECT_EQ(c.by_state.at(JobState::kAssigned), 1);
  EXPECT_EQ(c.by_state.at(JobState::kPending), 1);
  EXPECT_EQ(c.by_state.at(JobState::kRunning), 0);
  EXPECT_EQ(c.by_kind.at("plan").at(JobState::kDone), 2);
  EXPECT_EQ(c.by_kind.at("train").at(JobState::kPending), 1);
  EXPECT_EQ(c.results, 2);
  EXPECT_EQ(l->jobs_in_state(JobState::kAssigned).front().id, id(2));
}

// The plan SQLite picks for counts()' query, read straight off the file.
std::string counts_plan(const std::string& path, const char* drop_first = nullptr) {
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  if (drop_first) {
    EXPECT_EQ(sqlite3_exec(db, drop_first, nullptr, nullptr, nullptr), SQLITE_OK);
  }
  sqlite3_stmt* s = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(db,
                               "EXPLAIN QUERY PLAN SELECT kind, state, COUNT(*), SUM(duplicates) "
                               "FROM jobs GROUP BY kind, state",
                               -1, &s, nullptr),
            SQLITE_OK);
  std::string plan;
  while (sqlite3_step(s) == SQLITE_ROW)
    plan += std::string(reinterpret_cast<const char*>(sqlite3_column_text(s, 3))) + "; ";
  sqlite3_finalize(s);
  sqlite3_close(db);
  return plan;
}

// counts() runs once a second; reading every job's row (descriptor
// included) into a temporary sort cost time and heap that grew with the
// campaign.
TEST_F(LedgerTest, CountsWalkASmallCoveringIndexAndOlderLedgersGetIt) {
  {
    auto l = open();
    l->insert_jobs(jobs_);
  }
  std::string plan = counts_plan(path_);
  EXPECT_NE(plan.find("COVERING INDEX jobs_counts"), std::string::npos) << plan;
  EXPECT_EQ(plan.find("TEMP B-TREE"), std::string::npos) << plan;

  // A ledger written before the index existed gets it when a coordinator opens it.
  plan = counts_plan(path_, "DROP INDEX jobs_counts");
  EXPECT_NE(plan.find("TEMP B-TREE"), std::string::npos) << plan;
  {
    auto l = open();
    EXPECT_EQ(l->counts().total, 4);
  }
  plan = counts_plan(path_);
  EXPECT_NE(plan.find("COVERING INDEX jobs_counts"), std::string::npos) << plan;
}

// Ledgers reuse their prepared statements (coordinator/ledger/sql.cc,
// StatementCache). Ledgers opened and closed one after another — a new
// connection may get a closed one's address — and two open at once must each
// read only their own file, and a statement must never keep an earlier call's
// bindings or rows.
TEST_F(LedgerTest, ReusedStatementsNeverMixLedgersOrCalls) {
  const auto open_files = [] {
    return std::distance(fs::directory_iterator("/proc/self/fd"), fs::directory_iterator());
  };
  const auto files_before = open_files();
  for (int round = 0; round < 20; ++round) {
    const std::string other = (dir_ / ("other" + std::to_string(round) + ".db")).string();
    auto a = open();
    a->insert_jobs(jobs_);
    auto b = Ledger::open(other, campaign_.canonical(), [this] { return clock_; });
    b->insert_jobs({jobs_[0], jobs_[1]});
    if (round == 0) run(*a, 0);
    EXPECT_EQ(a->counts().total, 4) << round;
    EXPECT_EQ(b->counts().total, 2) << round;
    EXPECT_EQ(a->counts().by_state.at(JobState::kDone), 1) << round;
    EXPECT_EQ(
        b->counts().by_state.count(JobState::kDone) ? b->counts().by_state.at(JobState::kDone) : 0,
        0)
        << round;
    // The same query with other arguments, right after each other.
    EXPECT_EQ(a->job(id(0))->state, JobState::kDone) << round;
    EXPECT_EQ(a->job(id(2))->state, JobState::kPending) << round;
    EXPECT_FALSE(b->job(id(2)).has_value()) << round;
    EXPECT_EQ(b->job(id(0))->state, JobState::kPending) << round;
  }
  // A closed ledger's statements are finalised with it: a statement left
  // prepared would keep its connection, and the file, open.
  EXPECT_EQ(open_files(), files_before);
}

TEST_F(LedgerTest, ListsResultsWithTheirDescriptorsForTheReport) {
  auto l = open();
  l->insert_jobs(jobs_);
  for (size_t i = 0; i < 4; ++i) ASSERT_EQ(run(*l, i), RecordOutcome::kAccepted);
  const auto trainers = l->results(JobKind::kTrain);
  ASSERT_EQ(trainers.size(), 2u);
  EXPECT_EQ(trainers[0].job, id(2));
  EXPECT_EQ(trainers[0].descriptor.at("seed"), 1);
  EXPECT_EQ(trainers[1].descriptor.at("seed"), 2);
  EXPECT_EQ(trainers[1].payload, json({{"job", 3}}));
  EXPECT_EQ(l->results().size(), 4u);
}

TEST_F(LedgerTest, ThreadsSharingOneLedgerAssignAJobOnlyOnce) {
  auto l = open();
  l->insert_jobs(jobs_);
  std::atomic<int> won{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&, t] {
      for (size_t i = 0; i < 2; ++i)
        if (l->assign(id(i), "w" + std::to_string(t), 30)) ++won;
    });
  for (auto& t : threads) t.join();
  EXPECT_EQ(won.load(), 2);
}

TEST_F(LedgerTest, ASecondConnectionSeesEveryCommittedWrite) {
  auto l = open();
  l->insert_jobs(jobs_);
  auto reader = Ledger::open_existing(path_);
  run(*l, 0);
  EXPECT_EQ(reader->job(id(0))->state, JobState::kDone);
  EXPECT_EQ(reader->counts().results, 1);
}

// A coordinator killed mid-campaign, even inside a transaction, and restarted
// on the same file: finished jobs stay finished, the running one is re-leased
// with the next attempt number, nothing is renumbered.
TEST_F(LedgerTest, SurvivesACrashMidCampaign) {
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    // Child: no gtest assertions here; exit codes other than 9 mean trouble.
    try {
      double t = 1000;
      bool armed = false;
      int calls = 0;
      auto l = Ledger::open(path_, campaign_.canonical(), [&] {
        // expire_leases reads the clock once before its writes and once more
        // for the event after them: the kill lands between the two.
        if (armed && ++calls == 2) _exit(9);
        return t;
      });
      l->insert_jobs(jobs_);
      for (size_t i : {0, 1, 2}) {
        auto a = l->assign(id(i), "w1", 30);
        if (!a || !l->mark_running(id(i), a->attempt, "w1", 30)) _exit(3);
        if (i < 2 &&
            l->record_result(id(i), a->attempt, "w1", json{{"job", i}}) != RecordOutcome::kAccepted)
          _exit(4);
      }
      t = 2000;  // job 2's lease has passed
      armed = true;
      l->expire_leases(0);
      _exit(5);
    } catch (...) {
      _exit(6);
    }
  }
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_EQ(WEXITSTATUS(status), 9);

  clock_ = 2000;
  auto l = open();
  EXPECT_FALSE(l->created());
  EXPECT_EQ(l->insert_jobs(jobs_), 0) << "a restarted coordinator re-inserts nothing";
  const auto all = l->jobs();
  ASSERT_EQ(all.size(), 4u);
  for (size_t i = 0; i < 4; ++i) EXPECT_EQ(all[i].seq, static_cast<int64_t>(i + 1));
  EXPECT_EQ(all[0].state, JobState::kDone);
  EXPECT_EQ(all[1].state, JobState::kDone);
  EXPECT_EQ(all[2].state, JobState::kRunning) << "the interrupted expiry was rolled back";
  EXPECT_EQ(all[2].attempt, 1);
  EXPECT_EQ(all[3].state, JobState::kPending);
  EXPECT_EQ(l->results().size(), 2u);
  EXPECT_TRUE(l->events(10, EventKind::kLeaseExpired).empty());
  // The restarted coordinator re-leases the running job.
  EXPECT_EQ(l->expire_leases(0), (std::vector<std::string>{id(2)}));
  auto a = l->assign(id(2), "w2", 30);
  ASSERT_TRUE(a);
  EXPECT_EQ(a->attempt, 2);
  EXPECT_EQ(l->record_result(id(2), 2, "w2", json::object()), RecordOutcome::kAccepted);
  EXPECT_EQ(run(*l, 3), RecordOutcome::kAccepted);
  EXPECT_EQ(l->counts().results, 4);
}

// Group commit (the coordinator's tick): many writes, one commit.
TEST_F(LedgerTest, EveryWriteOfABatchIsOneCommit) {
  auto l = open();
  l->insert_jobs(jobs_);
  const int64_t before = l->commits();
  run(*l, 0);  // unbatched: assign, running mark, result are a commit each
  EXPECT_EQ(l->commits() - before, 3);
  const int64_t start = l->commits();
  {
    LedgerBatch batch(*l);
    EXPECT_TRUE(l->in_batch());
    run(*l, 1);
    l->log_event(EventKind::kMixedBuild, id(1), "w1", "in the batch");
    EXPECT_EQ(l->assign(id(2), "w2", 30)->attempt, 1);
    l->expire_leases(0);
    EXPECT_EQ(l->commits(), start) << "nothing is committed before the batch is";
    batch.commit();
  }
  EXPECT_FALSE(l->in_batch());
  EXPECT_EQ(l->commits() - start, 1);
  EXPECT_EQ(l->job(id(1))->state, JobState::kDone);
  EXPECT_EQ(l->job(id(2))->state, JobState::kAssigned);
  EXPECT_EQ(l->events(10, EventKind::kMixedBuild).size(), 1u);
  l->check_alive();  // the results count it expects is the committed one
}

TEST_F(LedgerTest, ABatchAppendsItsResultsToTheLogOnlyOnceCommitted) {
  auto l = open();
  l->insert_jobs(jobs_);
  auto reader = Ledger::open_existing(path_);
  LedgerBatch batch(*l);
  run(*l, 0);
  run(*l, 1);
  EXPECT_EQ(l->counts().results, 2) << "the batch reads its own writes";
  EXPECT_EQ(reader->counts().results, 0) << "another connection sees none before the commit";
  EXPECT_TRUE(read_results_log(results_log_path(path_)).results.empty());
  batch.commit();
  EXPECT_EQ(reader->counts().results, 2);
  const LogContents log = read_results_log(results_log_path(path_));
  ASSERT_EQ(log.results.size(), 2u);
  EXPECT_EQ(log.results[0].value("job", ""), id(0));
  EXPECT_EQ(log.results[1].value("job", ""), id(1));
}

TEST_F(LedgerTest, AnAbortedBatchLeavesNoTraceInTheLedgerOrTheLog) {
  auto l = open();
  l->insert_jobs(jobs_);
  run(*l, 0);
  {
    LedgerBatch batch(*l);
    run(*l, 1);
  }  // destroyed uncommitted: an exception in the tick
  EXPECT_EQ(l->job(id(1))->state, JobState::kPending);
  EXPECT_EQ(l->job(id(1))->attempt, 0);
  EXPECT_EQ(l->counts().results, 1);
  EXPECT_EQ(read_results_log(results_log_path(path_)).results.size(), 1u);
  l->check_alive();  // the rolled-back result is not expected
  EXPECT_EQ(run(*l, 1), RecordOutcome::kAccepted) << "the job runs again as attempt 1";
  EXPECT_EQ(l->result(id(1))->attempt, 1);
}

TEST_F(LedgerTest, ACallThatFailsInsideABatchUndoesOnlyItself) {
  auto l = open();
  l->insert_jobs(jobs_);
  LedgerBatch batch(*l);
  run(*l, 0);
  Job bad = jobs_[3];
  bad.descriptor["seed"] = 99;
  bad.id = job_id(bad.descriptor);
  bad.deps = {"0000000000000000"};
  EXPECT_THROW(l->insert_jobs({bad}), InputError);
  run(*l, 1);
  batch.commit();
  EXPECT_EQ(l->counts().results, 2);
  EXPECT_EQ(l->jobs().size(), 4u);
}

TEST_F(LedgerTest, BatchesDoNotNest) {
  auto l = open();
  LedgerBatch batch(*l);
  EXPECT_THROW(l->begin_batch(), std::logic_error);
  batch.commit();
  EXPECT_THROW(l->commit_batch(), std::logic_error);
}

// A coordinator killed inside a tick loses the tick's writes, none of which it
// acknowledged; everything of a committed batch survives, in the ledger and
// in its results log.
TEST_F(LedgerTest, AKilledBatchLosesOnlyWhatWasNeverAcknowledged) {
  {
    auto l = open();
    l->insert_jobs(jobs_);
  }
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    try {
      auto l = open();
      l->begin_batch();
      for (size_t i : {0, 1})
        if (run(*l, i) != RecordOutcome::kAccepted) _exit(3);
      l->commit_batch();  // acknowledged from here on
      l->begin_batch();
      if (run(*l, 2) != RecordOutcome::kAccepted) _exit(4);
      _exit(9);  // killed before this batch's commit
    } catch (...) {
      _exit(6);
    }
  }
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_EQ(WEXITSTATUS(status), 9);
  auto l = open();
  l->check_integrity();  // the ledger and its log agree
  EXPECT_EQ(l->job(id(0))->state, JobState::kDone);
  EXPECT_EQ(l->job(id(1))->state, JobState::kDone);
  EXPECT_EQ(l->job(id(2))->state, JobState::kPending) << "the unacknowledged tick is gone";
  const LogContents log = read_results_log(results_log_path(path_));
  ASSERT_EQ(log.results.size(), 2u);
  EXPECT_FALSE(log.torn_tail);
  EXPECT_EQ(run(*l, 2), RecordOutcome::kAccepted);
}

TEST(LedgerNames, StatesAndOutcomesHaveNames) {
  EXPECT_EQ(parse_state("running"), JobState::kRunning);
  EXPECT_STREQ(state_name(JobState::kFailed), "failed");
  EXPECT_THROW(parse_state("lost"), InputError);
  EXPECT_STREQ(outcome_name(RecordOutcome::kUnknownJob), "unknown_job");
  EXPECT_STREQ(outcome_name(ChunkOutcome::kComplete), "complete");
}

}  // namespace
}  // namespace tom::coord
