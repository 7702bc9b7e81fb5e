// The campaign ledger (docs/architecture.md, schema in docs/campaigns.md):
// one SQLite file per campaign in WAL mode holding the spec, every job with
// its state and attempts, every result, every dataset (as chunks) and a log of
// events such as rejected samples.
//
// Durability: every write is one IMMEDIATE transaction, committed with
// synchronous=FULL (fsync) except lease renewals and running marks, so a
// process killed at any instant leaves the file at the last committed call. A result counts once
// record_result has returned kAccepted. Nothing is renumbered on reopen: job rows keep their seq
// and attempt numbers. Group commit: inside a batch (LedgerBatch) the writes
// share one transaction and one fsync instead, and count only once the batch
// is committed (see begin_batch).
//
// Threads and processes: one Ledger object per process. Every method locks an
// internal mutex, so a Ledger may be shared by threads. Other processes may
// open the same file (e.g. `tomsweep status`); SQLite's busy timeout (10 s)
// serialises them.
//
// Times are seconds since the Unix epoch from the ledger's clock (the system
// clock unless a Clock is given, e.g. a fake one in tests).
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "coordinator/campaign/jobs.h"
#include "coordinator/ledger/results_log.h"

struct sqlite3;

namespace tom::coord {

// The ledger file is damaged, missing, or has lost committed results (it went
// backwards against its results log). A runtime failure (exit 1): the message
// names the path and says to run `tomsweep recover --db PATH`.
class LedgerDamaged : public std::runtime_error {
 public:
  explicit LedgerDamaged(const std::string& what) : std::runtime_error(what) {}
};

// SQLite failed on the ledger (the message names the statement and SQLite's
// reason: a full disk, a lock held too long), or a batch was rolled back by
// such a failure. A runtime failure (exit 1). Files beside the ledger that
// cannot be written or read (the results log, dataset copies, the lock) are
// tom::IoError; bad input is tom::InputError.
class LedgerError : public std::runtime_error {
 public:
  explicit LedgerError(const std::string& what) : std::runtime_error(what) {}
};

// The one-coordinator lock of a ledger: flock() on LEDGER.lock, held while
// the object lives and dropped by the kernel when the process dies (even by
// SIGKILL), so a stale lock never blocks a restart. The lock file holds the
// holder's "host H pid P". Thread-safe; acquiring a path this process already
// holds returns the same lock.
class LedgerLock {
 public:
  // Throws InputError "LEDGER: ledger in use by another coordinator (host H
  // pid P; lock LEDGER.lock)" if another process holds it (or the lock
  // cannot be made there: no such folder, no permission), tom::IoError if
  // the lock file cannot be created otherwise.
  static std::shared_ptr<LedgerLock> acquire(const std::string& ledger_path);
  ~LedgerLock();
  LedgerLock(const LedgerLock&) = delete;
  LedgerLock& operator=(const LedgerLock&) = delete;
  // "host H pid P" of this process.
  static std::string this_holder();

 private:
  explicit LedgerLock(int fd) : fd_(fd) {}
  int fd_;
};

// What Ledger::retry did.
struct RetryReport {
  std::vector<std::string> retried;     // failed -> pending
  std::vector<std::string> not_failed;  // "ID (state)": left alone
};

// What Ledger::recover rebuilt.
struct RecoverReport {
  int results = 0;                   // results restored
  int datasets = 0;                  // datasets restored from their copies
  int extra_from_old = 0;            // results found only in the damaged ledger
  std::vector<std::string> skipped;  // records not restored, each with why
  std::vector<std::string> moved;    // damaged files moved aside (new names)
  bool torn_tail = false;            // the log's last line was cut short (never acknowledged)
};

// Version of the ledger schema, stored in its meta table. Opening a ledger of
// an older version migrates it (schema.cc); a newer one is refused. 2: the
// events table has an attempt column, job_deps is gone (jobs.deps is the one
// copy of the dependencies).
constexpr int kLedgerSchema = 2;

// JobState, state_name and parse_state: coordinator/campaign/job.h.

// One row of the jobs table.
struct JobRecord {
  std::string id;
  int64_t seq = 0;  // insertion order, 1-based; never changes
  JobKind kind = JobKind::kPlan;
  nlohmann::json descriptor;
  std::vector<std::string> deps;
  JobState state = JobState::kPending;
  int attempt = 0;            // number of the latest attempt; 0 = never assigned
  std::string worker;         // worker of the latest attempt (or the winning one once done)
  double lease_deadline = 0;  // while assigned/running
  std::string error;          // last error reported
  int duplicates = 0;         // results dropped because one had already won
  double created = 0, updated = 0, finished = 0;
};

// What assign() hands out.
struct Assignment {
  std::string job;
  int attempt = 0;
  std::string worker;
  double lease_deadline = 0;
};

enum class RecordOutcome {
  kAccepted,    // committed: this is the job's result
  kDuplicate,   // the job already has a result; dropped and counted
  kUnknownJob,  // no such job in this ledger; logged
  kStale,       // (attempt, worker) was never handed out for this job; logged
  kInvalid,     // payload not a JSON object, or holds a non-finite number; logged
};
const char* outcome_name(RecordOutcome o);

enum class FailOutcome {
  kRetry,    // back to pending; the next assign() starts attempt + 1
  kFailed,   // attempt limit reached; the job is failed
  kIgnored,  // not the job's current (attempt, worker), or the job is not open
};

// Totals for `tomsweep status` and the coordinator's progress line.
struct LedgerCounts {
  std::map<JobState, int> by_state;                        // every state present, 0 if none
  std::map<std::string, std::map<JobState, int>> by_kind;  // "plan"/"train" -> state -> n
  int total = 0;
  int results = 0;     // committed results
  int duplicates = 0;  // duplicate results dropped
  int rejected = 0;    // samples rejected (events whose kind is_rejection)
};

// One committed result joined with its job.
struct ResultRecord {
  std::string job;
  JobKind kind = JobKind::kPlan;
  nlohmann::json descriptor;
  int attempt = 0;
  std::string worker;
  nlohmann::json payload;
  double committed = 0;
};

enum class ChunkOutcome {
  kStored,          // new chunk kept; the dataset is not complete yet
  kComplete,        // new chunk kept and every chunk is in; the hash verified
  kDuplicate,       // the same bytes were already stored (or the dataset is complete)
  kCorrupt,         // all chunks in but the content hash did not match: chunks dropped, logged
  kConflict,        // metadata or bytes differ from what is stored; logged
  kUnknownDataset,  // no planner job with this id; logged
};
const char* outcome_name(ChunkOutcome o);

struct DatasetInfo {
  std::string id;            // = the planner job id
  std::string content_hash;  // hex64(fnv1a64(whole file bytes))
  int64_t total_size = 0;    // bytes
  int chunk_count = 0;
  int chunks_stored = 0;
  bool complete = false;
  double created = 0, completed = 0;
};

// What an event records. Stored as its name (event_kind_name), which is what
// `tomsweep status` shows (docs/campaigns.md, table events).
enum class EventKind {
  kRejectedResult,    // "rejected_result": a result refused (see RecordOutcome)
  kRejectedChunk,     // "rejected_chunk": a dataset chunk refused
  kRejectedProgress,  // "rejected_progress": a progress message refused
  kRejectedWorker,    // "rejected_worker": a worker announcement refused
  kDuplicateResult,   // "duplicate_result": a second result of a done job
  kDatasetCorrupt,    // "dataset_corrupt": all chunks in, hash wrong
  kIgnoredFailure,    // "ignored_failure": a failure of no current attempt
  kAttemptFailed,     // "attempt_failed": a failed attempt below the limit
  kJobFailed,         // "job_failed": a job failed for good
  kLeaseExpired,      // "lease_expired"
  kLeaseReleased,     // "lease_released": its worker was lost
  kLeaseInterrupted,  // "lease_interrupted": `tomsweep run` was stopped
  kRetried,           // "retried": put back by `tomsweep retry`
  kRecovered,         // "recovered": the ledger was rebuilt by recover
  kMixedBuild,        // "mixed_build": a worker of another build
};
const char* event_kind_name(EventKind k);
// The kind named `name`; nothing if no kind has that name.
std::optional<EventKind> parse_event_kind(const std::string& name);
// True for the rejected_* kinds (LedgerCounts::rejected).
bool is_rejection(EventKind k);

struct Event {
  int64_t seq = 0;
  double time = 0;
  EventKind kind = EventKind::kRejectedResult;
  std::string job;
  std::string worker;
  int attempt = 0;  // the attempt it is about; 0 = none (or written before schema 2)
  std::string message;
};

class Ledger {
 public:
  using Clock = std::function<double()>;

  // Opens the ledger at `path` for campaign `spec` (a Campaign::canonical()).
  // Creates the file if missing. If it exists, it must hold the same spec:
  // otherwise throws InputError "PATH: ledger holds campaign 'NAME' with a
  // different spec; changed: KEY: OLD -> NEW; ...". Also InputError if the
  // file is not a tomsweep ledger or has a newer schema version (an older
  // one is migrated to kLedgerSchema); LedgerError on SQLite failures.
  static std::unique_ptr<Ledger> open(const std::string& path, const nlohmann::json& spec,
                                      Clock clock = {});
  // Opens an existing ledger whatever its spec (for status and reports),
  // migrating an older schema as open() does. Throws InputError if `path` is
  // missing or not a ledger.
  static std::unique_ptr<Ledger> open_existing(const std::string& path, Clock clock = {});

  // Rebuilds the ledger at `path` from its results log (and the dataset
  // copies beside it) for the campaign `spec` with its expanded `jobs`: the
  // damaged file (and its -wal/-shm) is moved to PATH.damaged-N, a fresh
  // ledger gets every job, every dataset whose copy verifies and every
  // result (first per job). Results only the damaged ledger still had (if it
  // can be read at all) are kept too. Throws InputError if the log is
  // missing, has no campaign record or holds another spec.
  static RecoverReport recover(const std::string& path, const nlohmann::json& spec,
                               const std::vector<Job>& jobs);

  ~Ledger();
  Ledger(const Ledger&) = delete;
  Ledger& operator=(const Ledger&) = delete;

  const std::string& path() const { return path_; }
  const nlohmann::json& spec() const { return spec_; }
  const std::string& spec_hash() const { return spec_hash_; }
  // True if open() created the file (a fresh campaign), false on resume.
  bool created() const { return created_; }
  // When the campaign was first started (ledger clock, Unix seconds); stays
  // the same across resumes.
  double started() const { return started_; }

  // Inserts jobs not yet present (by id), in order, after the existing ones;
  // present ids are left untouched. Every dep must be a job of the ledger or
  // of `jobs`. Returns the number inserted. Throws InputError on an unknown
  // dep or an id already present with a different descriptor.
  int insert_jobs(const std::vector<Job>& jobs);

  std::optional<JobRecord> job(const std::string& id) const;
  // Every job in seq order.
  std::vector<JobRecord> jobs() const;
  std::vector<JobRecord> jobs_in_state(JobState s) const;
  // Ids of pending jobs whose deps are all done, at most `limit`: first the
  // jobs handed back (started before: a lost worker, an expired lease, a
  // failed attempt), then those never started, each group in seq order, so a
  // freed slot goes to the oldest unfinished work. Only jobs of `kinds`, if
  // any are given.
  std::vector<std::string> ready_jobs(size_t limit = SIZE_MAX,
                                      const std::vector<JobKind>& kinds = {}) const;

  // Hands a ready pending job to `worker` with a lease of `lease_seconds`:
  // attempt + 1, state assigned. Returns nothing if the job is not pending or
  // not ready.
  std::optional<Assignment> assign(const std::string& job, const std::string& worker,
                                   double lease_seconds);
  // assigned -> running, renewing the lease. False unless (attempt, worker)
  // is the job's current, open attempt.
  bool mark_running(const std::string& job, int attempt, const std::string& worker,
                    double lease_seconds);
  // Pushes the lease deadline to now + lease_seconds. Same conditions.
  // mark_running and renew_lease commit without an fsync of their own (cheap
  // enough for every progress message): they survive a killed process; only a
  // power loss can undo them, leaving an older lease or "assigned".
  bool renew_lease(const std::string& job, int attempt, const std::string& worker,
                   double lease_seconds);
  // Every assigned/running job whose lease has passed goes back to pending
  // without using an attempt (an infrastructure fault, not a job fault); a
  // job lost `max_lost` times since its last retry is failed instead, "lost
  // N times" (0 = no limit). Returns the ids affected, in seq order.
  std::vector<std::string> expire_leases(int max_lost);
  // The same for every open job of `worker` (its liveliness was lost, or it
  // restarted).
  std::vector<std::string> release_worker(const std::string& worker, int max_lost);
  // Every open job back to pending, counting neither as an attempt nor as
  // lost: for `tomsweep run` stopped by a signal (its workers stop with it).
  std::vector<std::string> release_interrupted();
  // Puts failed jobs back to pending (`jobs` empty: every failed job); their
  // attempts so far no longer count towards either limit, and the attempts
  // table and an event "retried" keep their story. Throws InputError on an
  // unknown job id.
  RetryReport retry(const std::vector<std::string>& jobs);
  // Gives every assigned/running job a fresh lease of `lease_seconds`; for a
  // coordinator restarting on this ledger, so that workers still running
  // their jobs can report before the leases expire. Returns how many.
  int renew_all_leases(double lease_seconds);

  // Records the result of (job, attempt, worker). The first valid result of a
  // job wins, whichever of its attempts produced it; the job becomes done.
  // See RecordOutcome; every outcome but kAccepted is logged as an event.
  RecordOutcome record_result(const std::string& job, int attempt, const std::string& worker,
                              const nlohmann::json& payload);
  // Reports a failed attempt with `error`: failed for good once
  // `max_attempts` attempts of this job have failed since its last retry
  // (lost attempts do not count). See FailOutcome.
  FailOutcome fail(const std::string& job, int attempt, const std::string& worker,
                   const std::string& error, int max_attempts);

  // Full check, for a coordinator starting on this ledger: PRAGMA
  // quick_check, the meta and campaign rows, the results log's campaign, and
  // every result of the log present in the ledger. Results the ledger has
  // but the log lacks (a crash between commit and append) are appended to
  // the log. Throws LedgerDamaged, or InputError if the log is another
  // campaign's.
  void check_integrity();
  // Cheap check for every coordinator tick: the file is the one opened (not
  // deleted or replaced), did not shrink and still has its SQLite header, its
  // -wal was not deleted (its commits are first checkpointed into the file),
  // the meta row is there, and the results count is not below the results
  // this ledger has committed (and appended to the log). Never opens the
  // file itself (that would drop the process's SQLite locks). Throws
  // LedgerDamaged.
  void check_alive();

  LedgerCounts counts() const;
  // Committed results (of `kind` only, if given) in job seq order.
  std::vector<ResultRecord> results(std::optional<JobKind> kind = std::nullopt) const;
  std::optional<ResultRecord> result(const std::string& job) const;
  // Committed results of `kind` stored after `*cursor` (0: from the first),
  // in commit order; advances *cursor past them. A committed result never
  // changes, so a caller that keeps what it read sees each one once (the
  // adaptive coordinator's plan, which would otherwise reread every result
  // whenever a job ends). Thread-safe.
  std::vector<ResultRecord> results_after(JobKind kind, int64_t* cursor) const;

  // Stores chunk `index` (0-based, < chunk_count) of dataset `dataset` (a
  // planner job id) whose whole content has `total_size` bytes and hash
  // `content_hash`. When the last chunk arrives the chunks are joined and
  // verified. See ChunkOutcome.
  ChunkOutcome store_dataset_chunk(const std::string& dataset, const std::string& content_hash,
                                   int64_t total_size, int chunk_count, int index,
                                   const uint8_t* data, size_t size);
  std::optional<DatasetInfo> dataset_info(const std::string& dataset) const;
  std::vector<DatasetInfo> datasets() const;
  // One stored chunk, for serving it again; nothing if absent.
  std::optional<std::vector<uint8_t>> dataset_chunk(const std::string& dataset, int index) const;
  // The whole content of a complete dataset; nothing if absent or incomplete.
  std::optional<std::vector<uint8_t>> load_dataset(const std::string& dataset) const;

  // Group commit, for the coordinator's loop (one batch per tick). Between
  // begin_batch() and commit_batch() every write of this Ledger joins one
  // IMMEDIATE transaction (each call still atomic on its own, as a
  // SAVEPOINT), and the results-log records of the batch are held back.
  // commit_batch() commits with one fsync, then appends the held records
  // with one fsync; only once it has returned is anything of the batch
  // durable, so a caller must not acknowledge a result (or publish a state
  // it wrote) before. Reads see the batch's writes; other connections do
  // not until the commit. Do not call check_alive or check_integrity inside
  // a batch. begin_batch throws std::logic_error if a batch is open;
  // commit_batch throws std::logic_error without one, LedgerError if
  // SQLite failed or had rolled the batch back (then nothing of it counts).
  // abort_batch() rolls back an open batch (no-op without one). Writes of
  // other threads during a batch join it.
  void begin_batch();
  void commit_batch();
  void abort_batch();
  bool in_batch() const;
  // Write transactions this connection committed so far (a batch is one).
  int64_t commits() const;

  // Appends an event (e.g. a rejected sample the coordinator saw on DDS).
  void log_event(EventKind kind, const std::string& job, const std::string& worker,
                 const std::string& message);
  // The latest `limit` events (of `kind` only, if given), oldest first.
  // Throws InputError on a stored event of a kind this tomsweep does not know.
  std::vector<Event> events(size_t limit = 100, std::optional<EventKind> kind = {}) const;

 private:
  // Why open jobs go back to pending (expire_locked).
  enum class Release {
    kLeaseExpired,  // expire_leases: their lease has passed
    kWorkerLost,    // release_worker: of one worker
    kInterrupted,   // release_interrupted: every open job, costing nothing
  };

  Ledger(std::string path, Clock clock);
  void open_db(bool create);
  static bool create_whole(const std::string& path, const nlohmann::json& spec, const Clock& clock);
  void load_or_store_spec(const nlohmann::json* spec);
  double now() const;
  void event_locked(EventKind kind, const std::string& job, const std::string& worker,
                    const std::string& message, int attempt = 0);
  std::vector<std::string> expire_locked(Release why, const std::string& worker, int max_lost);
  // record_result's writes for an accepted result committed at `t`.
  void commit_result_locked(const std::string& job, int attempt, const std::string& worker,
                            const nlohmann::json& payload, double t);
  // For recover(): fills this fresh ledger (its jobs inserted) from `log` and
  // `old_results` (results-log records of the damaged ledger), commits, and
  // appends to the log what it lacks. Takes mu_ itself.
  void restore(const LogContents& log, const std::vector<nlohmann::json>& old_results,
               RecoverReport& rep);

  void append_log_locked(const nlohmann::json& rec);
  void log_dataset_locked(const std::string& id, const std::string& hash, int64_t size,
                          int chunk_count, int64_t chunk_size, const std::vector<uint8_t>& bytes);
  void note_files_locked();
  void repair_log_locked(const LogContents& log, const std::set<std::string>& logged_results,
                         const std::vector<std::string>& complete_datasets,
                         const std::vector<nlohmann::json>& results);

  std::string path_;
  Clock clock_;
  std::unique_ptr<ResultsLog> log_;
  int64_t results_seen_ = -1;  // results count at the last check; -1 = unknown
  bool batch_open_ = false;
  std::vector<nlohmann::json> batch_log_;  // results-log records of the open batch
  int64_t batch_results_ = 0;              // results recorded in the open batch
  int64_t commits_ = 0;                    // counted by SQLite's commit hook
  uint64_t db_ino_ = 0;
  int64_t db_size_ = 0;
  sqlite3* db_ = nullptr;
  nlohmann::json spec_;
  std::string spec_hash_;
  bool created_ = false;
  double started_ = 0;
  mutable std::mutex mu_;
};

// An open batch of `ledger` (Ledger::begin_batch) for one scope: commit()
// makes it durable; destroyed uncommitted (an exception), it is rolled back.
// Not thread-safe; the Ledger must outlive it.
class LedgerBatch {
 public:
  explicit LedgerBatch(Ledger& ledger);
  ~LedgerBatch();
  LedgerBatch(const LedgerBatch&) = delete;
  LedgerBatch& operator=(const LedgerBatch&) = delete;
  void commit();

 private:
  Ledger& ledger_;
  bool done_ = false;
};

}  // namespace tom::coord
