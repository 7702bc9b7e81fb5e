// The ledger's schema (coordinator/ledger/schema.cc): its version, the
// migration of older ledgers, the attempt column of events and the typed
// event kinds.
//
// tests/data/ledger-schema1.sqlite was written by the code of 3ee82d0
// (schema 1) for the campaign of tiny() below, four jobs in expand_jobs
// order, clock from 1000 s: jobs 0 and 1 (the planners) run to a result by
// w1; job 2 (trainer, deps on both planners) failed twice on w2 with "disk
// full" at a limit of 2, then `retry` (event "retried", message "2: put
// back ..."); job 3 assigned to w3 and its lease expired (lost once); one
// rejected result and one rejected chunk.
#include <sys/types.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include <gtest/gtest.h>
#include <sqlite3.h>

#include "coordinator/ledger/ledger.h"
#include "sim/base/error.h"
#include "tests/support/files.h"

namespace tom::coord {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

Campaign tiny() {
  return parse_campaign(R"(name = "tiny"
[grid]
maps = [5]
lr = [0.001]
seed = [1, 2]
arch = ["bel"]
)",
                        "tiny.toml");
}

// One value of `sql` on the ledger file at `path` (through SQLite itself,
// not the Ledger); "" if no row.
std::string sql_value(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READWRITE, nullptr), SQLITE_OK);
  sqlite3_stmt* s = nullptr;
  std::string out;
  if (sqlite3_prepare_v2(db, sql.c_str(), -1, &s, nullptr) == SQLITE_OK &&
      sqlite3_step(s) == SQLITE_ROW && sqlite3_column_text(s, 0))
    out = reinterpret_cast<const char*>(sqlite3_column_text(s, 0));
  sqlite3_finalize(s);
  sqlite3_close(db);
  return out;
}

void run_sql(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READWRITE, nullptr), SQLITE_OK);
  char* err = nullptr;
  EXPECT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &err), SQLITE_OK) << (err ? err : "");
  sqlite3_free(err);
  sqlite3_close(db);
}

class LedgerSchemaTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::fresh_dir("schema_" + test::current_test_name());
    path_ = (dir_ / "campaign.db").string();
    jobs_ = expand_jobs(campaign_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // A copy of the schema-1 ledger at path_.
  void copy_old_ledger() {
    fs::copy_file(std::string(TOM_SOURCE_DIR) + "/tests/data/ledger-schema1.sqlite", path_);
    ASSERT_EQ(sql_value(path_, "SELECT value FROM meta WHERE key = 'schema'"), "1");
  }
  std::unique_ptr<Ledger> open() {
    return Ledger::open(path_, campaign_.canonical(), [this] { return clock_; });
  }
  const std::string& id(size_t i) const { return jobs_[i].id; }

  fs::path dir_;
  std::string path_;
  Campaign campaign_ = tiny();
  std::vector<Job> jobs_;
  double clock_ = 2000.0;
};

TEST_F(LedgerSchemaTest, ALedgerOfSchema1OpensMigratedWithEveryJobResultAndEventKept) {
  copy_old_ledger();
  auto l = open();
  EXPECT_FALSE(l->created());
  EXPECT_EQ(sql_value(path_, "SELECT value FROM meta WHERE key = 'schema'"),
            std::to_string(kLedgerSchema));
  EXPECT_EQ(sql_value(path_, "SELECT name FROM sqlite_master WHERE name = 'job_deps'"), "")
      << "the second copy of the deps is gone";
  const auto jobs = l->jobs();
  ASSERT_EQ(jobs.size(), 4u);
  for (size_t i = 0; i < jobs.size(); ++i) {
    EXPECT_EQ(jobs[i].id, id(i));
    EXPECT_EQ(jobs[i].deps, jobs_[i].deps) << "deps in the campaign's order";
  }
  EXPECT_EQ(l->results().size(), 2u);
  const LedgerCounts c = l->counts();
  EXPECT_EQ(c.results, 2);
  EXPECT_EQ(c.rejected, 2) << "one rejected result, one rejected chunk";
  const auto retried = l->events(10, EventKind::kRetried);
  ASSERT_EQ(retried.size(), 1u);
  EXPECT_EQ(retried[0].attempt, 2) << "taken from the number its message started with";
  EXPECT_EQ(retried[0].job, id(2));
  EXPECT_EQ(retried[0].message.rfind("2: put back by tomsweep retry", 0), 0u)
      << "history is not rewritten: " << retried[0].message;
  EXPECT_EQ(l->events(100).size(), 6u);
  EXPECT_EQ(l->events(10, EventKind::kLeaseExpired).size(), 1u);
}

TEST_F(LedgerSchemaTest, AMigratedRetryStillWipesTheFailuresAndLossesBeforeIt) {
  copy_old_ledger();
  auto l = open();
  EXPECT_EQ(l->ready_jobs(), (std::vector<std::string>{id(2), id(3)}))
      << "both trainers ready: their planners are done";
  auto a = l->assign(id(2), "w2", 30);
  ASSERT_TRUE(a);
  EXPECT_EQ(a->attempt, 3);
  EXPECT_EQ(l->fail(id(2), 3, "w2", "disk full again", 2), FailOutcome::kRetry)
      << "only the failure after the retry counts: had the migration lost the retry's "
         "attempt, three would, and the job would fail";
  a = l->assign(id(3), "w3", 30);
  ASSERT_TRUE(a);
  EXPECT_EQ(a->attempt, 2);
  clock_ += 100;
  EXPECT_EQ(l->expire_leases(2), (std::vector<std::string>{id(3)}));
  EXPECT_EQ(l->job(id(3))->state, JobState::kFailed) << "lost twice, once before the migration";
  EXPECT_NE(l->job(id(3))->error.find("lost 2 times"), std::string::npos) << l->job(id(3))->error;
}

TEST_F(LedgerSchemaTest, ALedgerOfSchema1OpenedForReadingIsMigratedToo) {
  copy_old_ledger();
  {
    auto l = Ledger::open_existing(path_);
    EXPECT_EQ(l->counts().total, 4);
    EXPECT_EQ(l->events(10, EventKind::kRetried).at(0).attempt, 2);
  }
  EXPECT_EQ(sql_value(path_, "SELECT value FROM meta WHERE key = 'schema'"),
            std::to_string(kLedgerSchema));
  EXPECT_EQ(open()->jobs().size(), 4u) << "and opens again as a current ledger";
}

TEST_F(LedgerSchemaTest, ALedgerOfANewerSchemaIsRefusedNamingBothVersions) {
  open()->insert_jobs(jobs_);
  run_sql(path_, "UPDATE meta SET value = '3' WHERE key = 'schema'");
  // Without a results log beside it the file is bad input (with one, damage:
  // LedgerIntegrity's corpus).
  fs::remove(results_log_path(path_));
  try {
    open();
    FAIL() << "opened a ledger of schema 3";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path_ + ": ledger schema version 3, this tomsweep reads " +
                                         std::to_string(kLedgerSchema)),
              std::string::npos)
        << e.what();
  }
  EXPECT_THROW(Ledger::open_existing(path_), InputError);
}

TEST_F(LedgerSchemaTest, RetryKeepsItsAttemptInTheEventsColumnNotInTheMessage) {
  auto l = open();
  l->insert_jobs(jobs_);
  for (int k = 1; k <= 2; ++k) {
    auto a = l->assign(id(0), "w1", 30);
    ASSERT_TRUE(a);
    l->fail(id(0), a->attempt, "w1", "disk full", 2);
  }
  ASSERT_EQ(l->job(id(0))->state, JobState::kFailed);
  l->retry({id(0)});
  const auto ev = l->events(10, EventKind::kRetried);
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].attempt, 2);
  EXPECT_EQ(ev[0].message, "attempt 2: put back by tomsweep retry; it had failed with: disk full");
  EXPECT_EQ(l->events(10, EventKind::kJobFailed).at(0).attempt, 2);
  l.reset();
  // The message is for people: what it says does not change the count.
  run_sql(path_, "UPDATE events SET message = '0: edited' WHERE kind = 'retried'");
  l = open();
  auto a = l->assign(id(0), "w1", 30);
  ASSERT_TRUE(a);
  EXPECT_EQ(l->fail(id(0), a->attempt, "w1", "disk full", 2), FailOutcome::kRetry);
}

TEST_F(LedgerSchemaTest, EveryEventKindIsStoredByItsDocumentedName) {
  const std::vector<std::pair<EventKind, std::string>> names = {
      {EventKind::kRejectedResult, "rejected_result"},
      {EventKind::kRejectedChunk, "rejected_chunk"},
      {EventKind::kRejectedProgress, "rejected_progress"},
      {EventKind::kRejectedWorker, "rejected_worker"},
      {EventKind::kDuplicateResult, "duplicate_result"},
      {EventKind::kDatasetCorrupt, "dataset_corrupt"},
      {EventKind::kIgnoredFailure, "ignored_failure"},
      {EventKind::kAttemptFailed, "attempt_failed"},
      {EventKind::kJobFailed, "job_failed"},
      {EventKind::kLeaseExpired, "lease_expired"},
      {EventKind::kLeaseReleased, "lease_released"},
      {EventKind::kLeaseInterrupted, "lease_interrupted"},
      {EventKind::kRetried, "retried"},
      {EventKind::kRecovered, "recovered"},
      {EventKind::kMixedBuild, "mixed_build"},
  };
  auto l = open();
  l->insert_jobs(jobs_);
  int rejections = 0;
  for (const auto& [kind, name] : names) {
    EXPECT_EQ(event_kind_name(kind), name);
    EXPECT_EQ(parse_event_kind(name), kind);
    EXPECT_EQ(is_rejection(kind), name.rfind("rejected_", 0) == 0) << name;
    rejections += is_rejection(kind);
    l->log_event(kind, id(0), "w1", name);
  }
  EXPECT_FALSE(parse_event_kind("rejected_"));
  EXPECT_EQ(l->counts().rejected, rejections);
  const auto ev = l->events(100);
  ASSERT_EQ(ev.size(), names.size());
  for (size_t i = 0; i < ev.size(); ++i) {
    EXPECT_EQ(ev[i].kind, names[i].first);
    EXPECT_EQ(sql_value(path_, "SELECT kind FROM events WHERE seq = " + std::to_string(ev[i].seq)),
              names[i].second);
  }
}

TEST_F(LedgerSchemaTest, AnEventOfAnUnknownKindIsRefusedNamingIt) {
  open()->insert_jobs(jobs_);
  run_sql(path_, "INSERT INTO events(time, kind) VALUES (1, 'from_the_future')");
  try {
    open()->events();
    FAIL() << "read an event of an unknown kind";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("unknown kind 'from_the_future'"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace tom::coord
