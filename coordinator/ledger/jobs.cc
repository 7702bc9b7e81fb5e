// The job state machine (docs/campaigns.md "Job states"): jobs in, hand-outs,
// leases, results, failures and retries.
#include <sqlite3.h>

#include <cmath>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "coordinator/ledger/ledger.h"
#include "coordinator/ledger/ledger_internal.h"
#include "sim/base/error.h"

namespace tom::coord {

using nlohmann::json;
using namespace internal;

namespace {

// The error text of an attempt released by an interrupted run; such attempts
// count as neither failed nor lost (attempts_since_retry).
constexpr const char* kInterrupted = "interrupted";

// Attempts of `job` since its last `tomsweep retry` that were job faults
// (lost = false: outcome failed) or infrastructure faults (lost = true: lease
// expired or worker lost; an interrupted run counts as neither).
int attempts_since_retry(sqlite3* db, const std::string& job, bool lost) {
  static const std::string kSince =
      " AND attempt > (SELECT COALESCE(MAX(attempt), 0) FROM events"
      " WHERE kind = ?2 AND job = ?1)";
  static const std::string kLost =
      "SELECT COUNT(*) FROM attempts WHERE job = ?1 AND outcome IN ('expired', 'released')"
      " AND error NOT LIKE ?3 || '%'" +
      kSince;
  static const std::string kFailed =
      "SELECT COUNT(*) FROM attempts WHERE job = ?1 AND outcome = 'failed'" + kSince;
  Stmt s(db, (lost ? kLost : kFailed).c_str());
  s.bind(1, job).bind(2, event_kind_name(EventKind::kRetried));
  if (lost) s.bind(3, kInterrupted);
  s.step();
  return s.i32(0);
}

bool all_finite(const json& j) {
  if (j.is_number_float()) return std::isfinite(j.get<double>());
  if (j.is_structured()) {
    for (const auto& v : j)
      if (!all_finite(v)) return false;
  }
  return true;
}

// Inserts job `j` after `seq` unless present; throws InputError if its id,
// kind or stored descriptor do not match. Returns true if inserted.
bool insert_job(sqlite3* db, const Job& j, int64_t seq, double t) {
  if (j.id != job_id(j.descriptor))
    throw InputError("job " + j.id + ": id does not match its descriptor (expected " +
                     job_id(j.descriptor) + ")");
  if (j.descriptor.value("kind", "") != kind_name(j.kind))
    throw InputError("job " + j.id + ": kind does not match its descriptor");
  Stmt q(db, "SELECT descriptor FROM jobs WHERE id = ?");
  q.bind(1, j.id);
  if (q.step()) {
    if (q.text(0) != canonical_dump(j.descriptor))
      throw InputError("job " + j.id + ": already in the ledger with a different descriptor");
    return false;
  }
  Stmt(db,
       "INSERT INTO jobs(id, seq, kind, descriptor, deps, state, created, updated) "
       "VALUES (?, ?, ?, ?, ?, 'pending', ?, ?)")
      .bind(1, j.id)
      .bind(2, seq)
      .bind(3, kind_name(j.kind))
      .bind(4, canonical_dump(j.descriptor))
      .bind(5, json(j.deps).dump())
      .bind(6, t)
      .bind(7, t)
      .run();
  return true;
}

// Pushes the lease of `job` to t + lease_seconds if (attempt, worker) is its
// current, open attempt; `start` also marks it (and the attempt) running.
// False if it is not that attempt.
bool extend_lease(sqlite3* db, const std::string& job, int attempt, const std::string& worker,
                  double t, double lease_seconds, bool start) {
  Stmt u(db, start ? "UPDATE jobs SET state = 'running', lease_deadline = ?, updated = ? "
                     "WHERE id = ? AND attempt = ? AND worker = ? AND state IN ('assigned', "
                     "'running')"
                   : "UPDATE jobs SET lease_deadline = ?, updated = ? "
                     "WHERE id = ? AND attempt = ? AND worker = ? AND state IN ('assigned', "
                     "'running')");
  u.bind(1, t + lease_seconds).bind(2, t).bind(3, job).bind(4, attempt).bind(5, worker).run();
  if (changes(db) == 0) return false;
  if (start)
    Stmt(db,
         "UPDATE attempts SET outcome = 'running', started = ? WHERE job = ? AND attempt = ? "
         "AND outcome = 'assigned'")
        .bind(1, t)
        .bind(2, job)
        .bind(3, attempt)
        .run();
  return true;
}

}  // namespace

int Ledger::insert_jobs(const std::vector<Job>& jobs) {
  std::lock_guard<std::mutex> g(mu_);
  Tx tx(db_, batch_open_);
  std::set<std::string> batch;
  for (const Job& j : jobs) batch.insert(j.id);
  int64_t seq = 0;
  {
    Stmt s(db_, "SELECT COALESCE(MAX(seq), 0) FROM jobs");
    s.step();
    seq = s.i64(0);
  }
  const double t = now();
  std::vector<const Job*> inserted;
  std::set<std::string> done_in_batch;
  for (const Job& j : jobs) {
    if (!done_in_batch.insert(j.id).second) continue;  // repeated within the batch
    if (insert_job(db_, j, seq + 1, t)) {
      ++seq;
      inserted.push_back(&j);
    }
  }
  for (const Job* j : inserted)
    for (const std::string& d : j->deps) {
      if (batch.count(d)) continue;
      Stmt q(db_, "SELECT 1 FROM jobs WHERE id = ?");
      q.bind(1, d);
      if (!q.step()) throw InputError("job " + j->id + ": depends on unknown job " + d);
    }
  tx.commit();
  return static_cast<int>(inserted.size());
}

std::optional<Assignment> Ledger::assign(const std::string& job, const std::string& worker,
                                         double lease_seconds) {
  std::lock_guard<std::mutex> g(mu_);
  Tx tx(db_, batch_open_);
  Stmt q(db_,
         "SELECT attempt, (SELECT COUNT(*) FROM json_each(j.deps) d JOIN jobs x ON x.id = d.value"
         "  WHERE x.state != 'done') FROM jobs j WHERE id = ? AND state = 'pending'");
  q.bind(1, job);
  if (!q.step() || q.i64(1) != 0) return std::nullopt;
  Assignment a;
  a.job = job;
  a.attempt = q.i32(0) + 1;
  a.worker = worker;
  const double t = now();
  a.lease_deadline = t + lease_seconds;
  Stmt(db_,
       "UPDATE jobs SET state = 'assigned', attempt = ?, worker = ?, lease_deadline = ?, "
       "updated = ? WHERE id = ?")
      .bind(1, a.attempt)
      .bind(2, worker)
      .bind(3, a.lease_deadline)
      .bind(4, t)
      .bind(5, job)
      .run();
  Stmt(db_,
       "INSERT INTO attempts(job, attempt, worker, assigned, outcome) "
       "VALUES (?, ?, ?, ?, 'assigned')")
      .bind(1, job)
      .bind(2, a.attempt)
      .bind(3, worker)
      .bind(4, t)
      .run();
  tx.commit();
  return a;
}

bool Ledger::mark_running(const std::string& job, int attempt, const std::string& worker,
                          double lease_seconds) {
  std::lock_guard<std::mutex> g(mu_);
  RelaxedSync relaxed(db_);
  Tx tx(db_, batch_open_);
  if (!extend_lease(db_, job, attempt, worker, now(), lease_seconds, true)) return false;
  tx.commit();
  return true;
}

bool Ledger::renew_lease(const std::string& job, int attempt, const std::string& worker,
                         double lease_seconds) {
  std::lock_guard<std::mutex> g(mu_);
  RelaxedSync relaxed(db_);
  Tx tx(db_, batch_open_);
  const bool ok = extend_lease(db_, job, attempt, worker, now(), lease_seconds, false);
  tx.commit();
  return ok;
}

std::vector<std::string> Ledger::expire_locked(Release why, const std::string& worker,
                                               int max_lost) {
  // How each release selects its jobs and is written down.
  struct Way {
    const char* select;   // the open jobs it releases, in seq order
    const char* outcome;  // of the attempt
    const char* error;    // first words of the attempt's error
    EventKind event;
  };
  Way way{
      "SELECT id, attempt, worker FROM jobs WHERE state IN ('assigned', 'running') "
      "ORDER BY seq",
      "released", kInterrupted, EventKind::kLeaseInterrupted};
  if (why == Release::kLeaseExpired)
    way = {
        "SELECT id, attempt, worker FROM jobs WHERE state IN ('assigned', 'running') "
        "AND lease_deadline < ? ORDER BY seq",
        "expired", "lease expired", EventKind::kLeaseExpired};
  else if (why == Release::kWorkerLost)
    way = {
        "SELECT id, attempt, worker FROM jobs WHERE state IN ('assigned', 'running') "
        "AND worker = ? ORDER BY seq",
        "released", "worker lost", EventKind::kLeaseReleased};
  const bool interrupted = why == Release::kInterrupted;
  Tx tx(db_, batch_open_);
  const double t = now();
  struct Open {
    std::string id, worker;
    int attempt;
  };
  std::vector<Open> open;
  {
    Stmt s(db_, way.select);
    if (why == Release::kLeaseExpired) s.bind(1, t);
    if (why == Release::kWorkerLost) s.bind(1, worker);
    while (s.step()) open.push_back({s.text(0), s.text(2), s.i32(1)});
  }
  std::vector<std::string> out;
  for (const Open& o : open) {
    std::string error = std::string(way.error) + " on attempt " + std::to_string(o.attempt) +
                        " (worker " + o.worker + ")";
    Stmt(db_, "UPDATE attempts SET outcome = ?, ended = ?, error = ? WHERE job = ? AND attempt = ?")
        .bind(1, way.outcome)
        .bind(2, t)
        .bind(3, error)
        .bind(4, o.id)
        .bind(5, o.attempt)
        .run();
    // Infrastructure faults use no attempt; only a job that is lost again
    // and again (it may be what kills its workers) is failed.
    const int lost = interrupted ? 0 : attempts_since_retry(db_, o.id, true);
    const bool give_up = !interrupted && max_lost > 0 && lost >= max_lost;
    if (give_up)
      error = "lost " + std::to_string(lost) + " times (last: " + error + ")";
    else if (!interrupted)
      error += "; lost " + std::to_string(lost) + " time(s), no attempt used";
    Stmt(db_,
         "UPDATE jobs SET state = ?, lease_deadline = 0, error = ?, updated = ?, finished = ? "
         "WHERE id = ?")
        .bind(1, give_up ? "failed" : "pending")
        .bind(2, error)
        .bind(3, t)
        .bind(4, give_up ? t : 0.0)
        .bind(5, o.id)
        .run();
    event_locked(give_up ? EventKind::kJobFailed : way.event, o.id, o.worker, error, o.attempt);
    out.push_back(o.id);
  }
  tx.commit();
  return out;
}

std::vector<std::string> Ledger::expire_leases(int max_lost) {
  std::lock_guard<std::mutex> g(mu_);
  return expire_locked(Release::kLeaseExpired, "", max_lost);
}

std::vector<std::string> Ledger::release_worker(const std::string& worker, int max_lost) {
  std::lock_guard<std::mutex> g(mu_);
  if (worker.empty()) return {};
  return expire_locked(Release::kWorkerLost, worker, max_lost);
}

std::vector<std::string> Ledger::release_interrupted() {
  std::lock_guard<std::mutex> g(mu_);
  return expire_locked(Release::kInterrupted, "", 0);
}

RetryReport Ledger::retry(const std::vector<std::string>& jobs) {
  std::lock_guard<std::mutex> g(mu_);
  Tx tx(db_, batch_open_);
  std::vector<std::string> ids = jobs;
  if (ids.empty()) {
    Stmt s(db_, "SELECT id FROM jobs WHERE state = 'failed' ORDER BY seq");
    while (s.step()) ids.push_back(s.text(0));
  }
  RetryReport r;
  const double t = now();
  for (const std::string& id : ids) {
    Stmt q(db_, "SELECT state, attempt, error FROM jobs WHERE id = ?");
    q.bind(1, id);
    if (!q.step()) throw InputError("retry: no job '" + id + "' in " + path_);
    if (q.text(0) != "failed") {
      r.not_failed.push_back(id + " (" + q.text(0) + ")");
      continue;
    }
    Stmt(db_,
         "UPDATE jobs SET state = 'pending', error = '', updated = ?, finished = 0 WHERE id = ?")
        .bind(1, t)
        .bind(2, id)
        .run();
    // Attempts up to the event's attempt no longer count towards either
    // limit (attempts_since_retry).
    const int attempt = q.i32(1);
    event_locked(EventKind::kRetried, id, "",
                 "attempt " + std::to_string(attempt) +
                     ": put back by tomsweep retry; it had failed with: " + q.text(2),
                 attempt);
    r.retried.push_back(id);
  }
  tx.commit();
  return r;
}

int Ledger::renew_all_leases(double lease_seconds) {
  std::lock_guard<std::mutex> g(mu_);
  Tx tx(db_, batch_open_);
  const double t = now();
  Stmt(db_,
       "UPDATE jobs SET lease_deadline = ?, updated = ? WHERE state IN ('assigned', 'running')")
      .bind(1, t + lease_seconds)
      .bind(2, t)
      .run();
  const int n = changes(db_);
  tx.commit();
  return n;
}

RecordOutcome Ledger::record_result(const std::string& job, int attempt, const std::string& worker,
                                    const json& payload) {
  std::lock_guard<std::mutex> g(mu_);
  Tx tx(db_, batch_open_);
  auto reject = [&](RecordOutcome o, const std::string& why) {
    event_locked(
        o == RecordOutcome::kDuplicate ? EventKind::kDuplicateResult : EventKind::kRejectedResult,
        job, worker,
        std::string(outcome_name(o)) + ": attempt " + std::to_string(attempt) + ": " + why,
        attempt);
    tx.commit();
    return o;
  };
  std::string state;
  {
    Stmt q(db_, "SELECT state FROM jobs WHERE id = ?");
    q.bind(1, job);
    if (!q.step()) return reject(RecordOutcome::kUnknownJob, "no such job in this campaign");
    state = q.text(0);
  }
  if (!payload.is_object()) return reject(RecordOutcome::kInvalid, "payload is not a JSON object");
  if (!all_finite(payload))
    return reject(RecordOutcome::kInvalid, "payload holds a non-finite number");
  {
    Stmt q(db_, "SELECT worker FROM attempts WHERE job = ? AND attempt = ?");
    q.bind(1, job).bind(2, attempt);
    if (!q.step()) return reject(RecordOutcome::kStale, "this attempt was never assigned");
    if (q.text(0) != worker)
      return reject(RecordOutcome::kStale, "attempt was assigned to worker " + q.text(0));
  }
  if (state == "done") {
    Stmt(db_, "UPDATE jobs SET duplicates = duplicates + 1 WHERE id = ?").bind(1, job).run();
    return reject(RecordOutcome::kDuplicate, "the job already has a result");
  }
  const double t = now();
  commit_result_locked(job, attempt, worker, payload, t);
  tx.commit();
  if (batch_open_)
    ++batch_results_;
  else if (results_seen_ >= 0)
    ++results_seen_;
  append_log_locked(result_record(job, attempt, worker, payload, t));
  return RecordOutcome::kAccepted;
}

void Ledger::commit_result_locked(const std::string& job, int attempt, const std::string& worker,
                                  const json& payload, double t) {
  Stmt(db_, "INSERT INTO results(job, attempt, worker, payload, committed) VALUES (?, ?, ?, ?, ?)")
      .bind(1, job)
      .bind(2, attempt)
      .bind(3, worker)
      .bind(4, canonical_dump(payload))
      .bind(5, t)
      .run();
  Stmt(db_,
       "UPDATE jobs SET state = 'done', worker = ?, lease_deadline = 0, error = '', updated = ?, "
       "finished = ? WHERE id = ?")
      .bind(1, worker)
      .bind(2, t)
      .bind(3, t)
      .bind(4, job)
      .run();
  Stmt(db_, "UPDATE attempts SET outcome = 'done', ended = ? WHERE job = ? AND attempt = ?")
      .bind(1, t)
      .bind(2, job)
      .bind(3, attempt)
      .run();
  Stmt(db_,
       "UPDATE attempts SET outcome = 'superseded', ended = ? WHERE job = ? AND attempt != ? "
       "AND outcome IN ('assigned', 'running')")
      .bind(1, t)
      .bind(2, job)
      .bind(3, attempt)
      .run();
}

FailOutcome Ledger::fail(const std::string& job, int attempt, const std::string& worker,
                         const std::string& error, int max_attempts) {
  std::lock_guard<std::mutex> g(mu_);
  Tx tx(db_, batch_open_);
  const std::string message = "attempt " + std::to_string(attempt) + ": " + error;
  {
    Stmt q(db_,
           "SELECT 1 FROM jobs WHERE id = ? AND attempt = ? AND worker = ? "
           "AND state IN ('assigned', 'running')");
    q.bind(1, job).bind(2, attempt).bind(3, worker);
    if (!q.step()) {
      event_locked(EventKind::kIgnoredFailure, job, worker, message, attempt);
      tx.commit();
      return FailOutcome::kIgnored;
    }
  }
  const double t = now();
  Stmt(db_,
       "UPDATE attempts SET outcome = 'failed', ended = ?, error = ? WHERE job = ? AND attempt = ?")
      .bind(1, t)
      .bind(2, error)
      .bind(3, job)
      .bind(4, attempt)
      .run();
  // Only job faults count: attempt numbers also grow with lost attempts.
  const bool give_up = max_attempts > 0 && attempts_since_retry(db_, job, false) >= max_attempts;
  Stmt(db_,
       "UPDATE jobs SET state = ?, lease_deadline = 0, error = ?, updated = ?, finished = ? "
       "WHERE id = ?")
      .bind(1, give_up ? "failed" : "pending")
      .bind(2, error)
      .bind(3, t)
      .bind(4, give_up ? t : 0.0)
      .bind(5, job)
      .run();
  event_locked(give_up ? EventKind::kJobFailed : EventKind::kAttemptFailed, job, worker, message,
               attempt);
  tx.commit();
  return give_up ? FailOutcome::kFailed : FailOutcome::kRetry;
}

}  // namespace tom::coord
