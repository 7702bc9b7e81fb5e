// Reads of jobs, results and counts, and the events log with its kinds.
#include <sqlite3.h>

#include <algorithm>
#include <mutex>
#include <string>
#include <vector>

#include "coordinator/ledger/ledger.h"
#include "coordinator/ledger/ledger_internal.h"
#include "sim/base/error.h"

namespace tom::coord {

using nlohmann::json;
using namespace internal;

namespace {

// Every event kind with its stored name; the names never change (old
// ledgers and docs/orchestration.md use them).
struct KindName {
  EventKind kind;
  const char* name;
};
constexpr KindName kEventKinds[] = {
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

// "SELECT COUNT(*) FROM events WHERE kind IN ('rejected_result', ...)".
std::string count_rejections_sql() {
  std::string in;
  for (const KindName& k : kEventKinds)
    if (is_rejection(k.kind)) in += std::string(in.empty() ? "'" : ", '") + k.name + "'";
  return "SELECT COUNT(*) FROM events WHERE kind IN (" + in + ")";
}

const char* kJobColumns =
    "id, seq, kind, descriptor, deps, state, attempt, worker, lease_deadline, error, duplicates, "
    "created, updated, finished";

JobRecord read_job(const Stmt& s) {
  JobRecord r;
  r.id = s.text(0);
  r.seq = s.i64(1);
  r.kind = parse_kind(s.text(2));
  r.descriptor = stored_json(s.text(3), "job " + r.id + ": descriptor");
  const json deps = stored_json(s.text(4), "job " + r.id + ": deps");
  if (!deps.is_array()) throw InputError("ledger: job " + r.id + ": deps is not a list");
  r.deps = deps.get<std::vector<std::string>>();
  r.state = parse_state(s.text(5));
  r.attempt = s.i32(6);
  r.worker = s.text(7);
  r.lease_deadline = s.dbl(8);
  r.error = s.text(9);
  r.duplicates = s.i32(10);
  r.created = s.dbl(11);
  r.updated = s.dbl(12);
  r.finished = s.dbl(13);
  return r;
}

const char* kResultQuery =
    "SELECT r.job, j.kind, j.descriptor, r.attempt, r.worker, r.payload, r.committed "
    "FROM results r JOIN jobs j ON j.id = r.job";

ResultRecord read_result(const Stmt& s) {
  ResultRecord r;
  r.job = s.text(0);
  r.kind = parse_kind(s.text(1));
  r.descriptor = stored_json(s.text(2), "job " + r.job + ": descriptor");
  r.attempt = s.i32(3);
  r.worker = s.text(4);
  r.payload = stored_json(s.text(5), "result of job " + r.job);
  r.committed = s.dbl(6);
  return r;
}

}  // namespace

const char* outcome_name(RecordOutcome o) {
  switch (o) {
    case RecordOutcome::kAccepted:
      return "accepted";
    case RecordOutcome::kDuplicate:
      return "duplicate";
    case RecordOutcome::kUnknownJob:
      return "unknown_job";
    case RecordOutcome::kStale:
      return "stale";
    case RecordOutcome::kInvalid:
      return "invalid";
  }
  return "?";
}

const char* event_kind_name(EventKind k) {
  for (const KindName& e : kEventKinds)
    if (e.kind == k) return e.name;
  return "?";
}

std::optional<EventKind> parse_event_kind(const std::string& name) {
  for (const KindName& e : kEventKinds)
    if (name == e.name) return e.kind;
  return std::nullopt;
}

bool is_rejection(EventKind k) {
  return k == EventKind::kRejectedResult || k == EventKind::kRejectedChunk ||
         k == EventKind::kRejectedProgress || k == EventKind::kRejectedWorker;
}

std::optional<JobRecord> Ledger::job(const std::string& id) const {
  std::lock_guard<std::mutex> g(mu_);
  Stmt s(db_, (std::string("SELECT ") + kJobColumns + " FROM jobs WHERE id = ?").c_str());
  s.bind(1, id);
  if (!s.step()) return std::nullopt;
  return read_job(s);
}

std::vector<JobRecord> Ledger::jobs() const {
  std::lock_guard<std::mutex> g(mu_);
  Stmt s(db_, (std::string("SELECT ") + kJobColumns + " FROM jobs ORDER BY seq").c_str());
  std::vector<JobRecord> out;
  while (s.step()) out.push_back(read_job(s));
  return out;
}

std::vector<JobRecord> Ledger::jobs_in_state(JobState st) const {
  std::lock_guard<std::mutex> g(mu_);
  Stmt s(
      db_,
      (std::string("SELECT ") + kJobColumns + " FROM jobs WHERE state = ? ORDER BY seq").c_str());
  s.bind(1, state_name(st));
  std::vector<JobRecord> out;
  while (s.step()) out.push_back(read_job(s));
  return out;
}

std::vector<std::string> Ledger::ready_jobs(size_t limit, const std::vector<JobKind>& kinds) const {
  std::string of_kinds;  // "" = every kind
  for (const JobKind k : kinds)
    of_kinds += std::string(of_kinds.empty() ? " AND kind IN (" : ", ") + "'" + kind_name(k) + "'";
  if (!of_kinds.empty()) of_kinds += ")";
  std::lock_guard<std::mutex> g(mu_);
  Stmt s(db_,
         ("SELECT id FROM jobs j WHERE state = 'pending'" + of_kinds +
          " AND NOT EXISTS ("
          "  SELECT 1 FROM json_each(j.deps) d JOIN jobs x ON x.id = d.value"
          "  WHERE x.state != 'done') "
          "ORDER BY attempt = 0, seq LIMIT ?")  // handed-back jobs first
             .c_str());
  s.bind(1, sql_limit(limit));
  std::vector<std::string> out;
  while (s.step()) out.push_back(s.text(0));
  return out;
}

LedgerCounts Ledger::counts() const {
  static const std::string kCountRejections = count_rejections_sql();
  std::lock_guard<std::mutex> g(mu_);
  LedgerCounts c;
  for (JobState s : {JobState::kPending, JobState::kAssigned, JobState::kRunning, JobState::kDone,
                     JobState::kFailed})
    c.by_state[s] = 0;
  {
    Stmt s(db_, "SELECT kind, state, COUNT(*), SUM(duplicates) FROM jobs GROUP BY kind, state");
    while (s.step()) {
      const JobState st = parse_state(s.text(1));
      const int n = s.i32(2);
      c.by_state[st] += n;
      c.by_kind[s.text(0)][st] += n;
      c.total += n;
      c.duplicates += s.i32(3);
    }
  }
  {
    Stmt s(db_, "SELECT COUNT(*) FROM results");
    s.step();
    c.results = s.i32(0);
  }
  {
    Stmt s(db_, kCountRejections.c_str());
    s.step();
    c.rejected = s.i32(0);
  }
  return c;
}

std::vector<ResultRecord> Ledger::results(std::optional<JobKind> kind) const {
  static const std::string kSql =
      std::string(kResultQuery) + " WHERE ? = '' OR j.kind = ? " + "ORDER BY j.seq";
  std::lock_guard<std::mutex> g(mu_);
  Stmt s(db_, kSql.c_str());
  const std::string k = kind ? kind_name(*kind) : "";
  s.bind(1, k).bind(2, k);
  std::vector<ResultRecord> out;
  while (s.step()) out.push_back(read_result(s));
  return out;
}

std::optional<ResultRecord> Ledger::result(const std::string& job) const {
  static const std::string kSql = std::string(kResultQuery) + " WHERE r.job = ?";
  std::lock_guard<std::mutex> g(mu_);
  Stmt s(db_, kSql.c_str());
  s.bind(1, job);
  if (!s.step()) return std::nullopt;
  return read_result(s);
}

std::vector<ResultRecord> Ledger::results_after(JobKind kind, int64_t* cursor) const {
  // kResultQuery's columns, then the row id (column 7).
  static const char* kSql =
      "SELECT r.job, j.kind, j.descriptor, r.attempt, r.worker, r.payload, r.committed, r.rowid "
      "FROM results r JOIN jobs j ON j.id = r.job WHERE j.kind = ? AND r.rowid > ? "
      "ORDER BY r.rowid";
  std::lock_guard<std::mutex> g(mu_);
  Stmt s(db_, kSql);
  s.bind(1, kind_name(kind)).bind(2, *cursor);
  std::vector<ResultRecord> out;
  while (s.step()) {
    out.push_back(read_result(s));
    *cursor = s.i64(7);
  }
  return out;
}

void Ledger::event_locked(EventKind kind, const std::string& job, const std::string& worker,
                          const std::string& message, int attempt) {
  Stmt(db_,
       "INSERT INTO events(time, kind, job, worker, message, attempt) VALUES (?, ?, ?, ?, ?, ?)")
      .bind(1, now())
      .bind(2, event_kind_name(kind))
      .bind(3, job)
      .bind(4, worker)
      .bind(5, message)
      .bind(6, attempt)
      .run();
}

void Ledger::log_event(EventKind kind, const std::string& job, const std::string& worker,
                       const std::string& message) {
  std::lock_guard<std::mutex> g(mu_);
  Tx tx(db_, batch_open_);
  event_locked(kind, job, worker, message);
  tx.commit();
}

std::vector<Event> Ledger::events(size_t limit, std::optional<EventKind> kind) const {
  std::lock_guard<std::mutex> g(mu_);
  Stmt s(db_,
         "SELECT seq, time, kind, job, worker, attempt, message FROM events "
         "WHERE ? = '' OR kind = ? ORDER BY seq DESC LIMIT ?");
  const std::string name = kind ? event_kind_name(*kind) : "";
  s.bind(1, name).bind(2, name).bind(3, sql_limit(limit));
  std::vector<Event> out;
  while (s.step()) {
    const auto k = parse_event_kind(s.text(2));
    if (!k)
      throw InputError("ledger " + path_ + ": event " + std::to_string(s.i64(0)) +
                       " has an unknown kind '" + s.text(2) + "'");
    out.push_back({s.i64(0), s.dbl(1), *k, s.text(3), s.text(4), s.i32(5), s.text(6)});
  }
  std::reverse(out.begin(), out.end());
  return out;
}

}  // namespace tom::coord
