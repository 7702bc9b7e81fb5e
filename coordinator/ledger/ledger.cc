#include "coordinator/ledger/ledger.h"

#include <fcntl.h>
#include <sqlite3.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <mutex>
#include <set>
#include <stdexcept>
#include <unordered_map>
#include <utility>

#include "coordinator/ledger/results_log.h"
#include "sim/base/error.h"
#include "sim/base/files.h"

namespace tom::coord {

using nlohmann::json;

namespace {

// SQLite failure with its result code, so open() can tell "not a database"
// (bad input) from an I/O error (runtime failure).
class SqlError : public std::runtime_error {
 public:
  SqlError(int code, const std::string& what) : std::runtime_error(what), code_(code) {}
  int code() const { return code_; }

 private:
  int code_;
};

// A full disk is the machine's fault, not the ledger's: tom::IoError in the
// form every write uses ("cannot write 'PATH': ..."), naming the ledger file.
void throw_if_full(sqlite3* db, int rc, const std::string& what) {
  if ((rc & 0xff) != SQLITE_FULL) return;
  const char* file = db ? sqlite3_db_filename(db, "main") : nullptr;
  throw IoError("cannot write ledger '" + std::string(file ? file : "?") + "': " + what);
}

void check(sqlite3* db, int rc, const char* what) {
  if (rc == SQLITE_OK || rc == SQLITE_ROW || rc == SQLITE_DONE) return;
  throw_if_full(db, rc,
                std::string(db ? sqlite3_errmsg(db) : sqlite3_errstr(rc)) + " (in " + what + ")");
  throw SqlError(
      rc, std::string("ledger: ") + what + ": " + (db ? sqlite3_errmsg(db) : sqlite3_errstr(rc)));
}

void exec(sqlite3* db, const char* sql) {
  char* err = nullptr;
  const int rc = sqlite3_exec(db, sql, nullptr, nullptr, &err);
  if (rc != SQLITE_OK) {
    const std::string msg = err ? err : sqlite3_errstr(rc);
    sqlite3_free(err);
    throw_if_full(db, rc, msg + " (in " + std::string(sql).substr(0, 60) + ")");
    throw SqlError(rc, std::string("ledger: ") + msg + " in: " + std::string(sql).substr(0, 60));
  }
}

// Prepared statements kept for reuse, per connection and SQL text. Preparing
// was a fifth of the coordinator's CPU (perf, docs/performance.md): every
// ledger call prepared and finalised its statements anew. A statement is
// idle here (reset, bindings cleared, so it holds no lock) or taken by one
// Stmt; Ledger's destructor finalises a connection's statements before it
// closes it. Thread-safe (one mutex); a connection itself is used under the
// Ledger's mutex, as before.
class StatementCache {
 public:
  static StatementCache& instance() {
    static StatementCache* c = new StatementCache;  // never destroyed: used at exit
    return *c;
  }
  // An idle statement for (db, sql), or nullptr.
  sqlite3_stmt* take(sqlite3* db, const char* sql) {
    std::lock_guard<std::mutex> g(mu_);
    auto c = idle_.find(db);
    if (c == idle_.end()) return nullptr;
    auto it = c->second.find(sql);
    if (it == c->second.end()) return nullptr;
    sqlite3_stmt* s = it->second;
    c->second.erase(it);
    return s;
  }
  // Keeps a statement that a Stmt is done with; finalises it beyond the bound.
  void give_back(sqlite3* db, sqlite3_stmt* s) {
    sqlite3_reset(s);
    sqlite3_clear_bindings(s);
    std::lock_guard<std::mutex> g(mu_);
    auto& c = idle_[db];
    if (c.size() >= kMaxPerConnection) {
      sqlite3_finalize(s);
      return;
    }
    c.emplace(sqlite3_sql(s), s);
  }
  // Finalises every idle statement of `db` (before sqlite3_close).
  void forget(sqlite3* db) {
    std::lock_guard<std::mutex> g(mu_);
    auto c = idle_.find(db);
    if (c == idle_.end()) return;
    for (auto& e : c->second) sqlite3_finalize(e.second);
    idle_.erase(c);
  }

 private:
  static constexpr size_t kMaxPerConnection = 256;
  std::mutex mu_;
  std::unordered_map<sqlite3*, std::unordered_multimap<std::string, sqlite3_stmt*>> idle_;
};

// One prepared statement, from the cache or prepared now; back to the cache
// on destruction.
class Stmt {
 public:
  Stmt(sqlite3* db, const char* sql) : db_(db), s_(StatementCache::instance().take(db, sql)) {
    if (s_ == nullptr) check(db, sqlite3_prepare_v2(db, sql, -1, &s_, nullptr), sql);
  }
  ~Stmt() {
    if (s_ != nullptr) StatementCache::instance().give_back(db_, s_);
  }
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;

  Stmt& bind(int i, const std::string& v) {
    check(db_, sqlite3_bind_text(s_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT),
          "bind");
    return *this;
  }
  Stmt& bind(int i, const char* v) { return bind(i, std::string(v)); }
  Stmt& bind(int i, int64_t v) {
    check(db_, sqlite3_bind_int64(s_, i, v), "bind");
    return *this;
  }
  Stmt& bind(int i, int v) { return bind(i, static_cast<int64_t>(v)); }
  Stmt& bind(int i, double v) {
    check(db_, sqlite3_bind_double(s_, i, v), "bind");
    return *this;
  }
  Stmt& bind_blob(int i, const uint8_t* data, size_t size) {
    check(db_,
          sqlite3_bind_blob64(s_, i, size ? data : reinterpret_cast<const uint8_t*>(""), size,
                              SQLITE_TRANSIENT),
          "bind");
    return *this;
  }
  // Returns true if a row is available.
  bool step() {
    const int rc = sqlite3_step(s_);
    check(db_, rc, sqlite3_sql(s_));
    return rc == SQLITE_ROW;
  }
  void run() {
    while (step()) {
    }
  }
  std::string text(int c) const {
    const auto* p = sqlite3_column_text(s_, c);
    return p ? std::string(reinterpret_cast<const char*>(p),
                           static_cast<size_t>(sqlite3_column_bytes(s_, c)))
             : std::string();
  }
  int64_t i64(int c) const { return sqlite3_column_int64(s_, c); }
  int i32(int c) const { return static_cast<int>(sqlite3_column_int64(s_, c)); }
  double dbl(int c) const { return sqlite3_column_double(s_, c); }
  std::vector<uint8_t> blob(int c) const {
    const auto* p = static_cast<const uint8_t*>(sqlite3_column_blob(s_, c));
    const int n = sqlite3_column_bytes(s_, c);
    return p ? std::vector<uint8_t>(p, p + n) : std::vector<uint8_t>();
  }

 private:
  sqlite3* db_;
  sqlite3_stmt* s_ = nullptr;
};

// BEGIN IMMEDIATE ... COMMIT; rolled back if destroyed uncommitted (an
// exception), so a failed call leaves no partial write. Inside an open batch
// (Ledger::begin_batch) it is a SAVEPOINT of the batch's transaction instead:
// the call stays atomic, and the batch's one COMMIT makes it durable.
class Tx {
 public:
  // `in_batch`: the ledger has a batch open. SQLite rolls a whole transaction
  // back on some errors (I/O, full disk); then the batch's writes are gone
  // and nothing may be written outside it.
  explicit Tx(sqlite3* db, bool in_batch = false)
      : db_(db), nested_(sqlite3_get_autocommit(db) == 0) {
    if (in_batch && !nested_)
      throw std::runtime_error("ledger: the open batch was rolled back by an earlier error");
    exec(db, nested_ ? "SAVEPOINT tom_call" : "BEGIN IMMEDIATE");
  }
  ~Tx() {
    if (done_) return;
    sqlite3_exec(db_, nested_ ? "ROLLBACK TO tom_call; RELEASE tom_call" : "ROLLBACK", nullptr,
                 nullptr, nullptr);
  }
  Tx(const Tx&) = delete;
  Tx& operator=(const Tx&) = delete;
  void commit() {
    exec(db_, nested_ ? "RELEASE tom_call" : "COMMIT");
    done_ = true;
  }

 private:
  sqlite3* db_;
  bool nested_;
  bool done_ = false;
};

// Commits without an fsync for the duration (WAL + synchronous=NORMAL): the
// transaction survives a killed process, and only a power loss can undo it.
// For lease renewals and running marks, which come with every progress
// message and which a restarted coordinator redoes anyway (renew_all_leases).
// The next FULL commit makes them durable too.
// Inside a batch it does nothing: the batch commits with an fsync anyway.
class RelaxedSync {
 public:
  explicit RelaxedSync(sqlite3* db) : db_(sqlite3_get_autocommit(db) ? db : nullptr) {
    if (db_) exec(db_, "PRAGMA synchronous = NORMAL");
  }
  ~RelaxedSync() {
    if (db_) sqlite3_exec(db_, "PRAGMA synchronous = FULL", nullptr, nullptr, nullptr);
  }
  RelaxedSync(const RelaxedSync&) = delete;
  RelaxedSync& operator=(const RelaxedSync&) = delete;

 private:
  sqlite3* db_;
};

// Indexes added to older ledgers when a coordinator opens them (an index
// needs no schema bump). jobs_ready: ready_jobs' order (handed-back jobs
// first, then seq) read straight off an index, so a page of ready jobs costs
// its size, not the queue's. jobs_counts: counts() (once a second) walks this
// small covering index in GROUP BY order instead of reading every job's row,
// descriptor included, into a temporary sort; that sort's transient buffers
// fragmented the coordinator's heap by ~0.5 KB per job over a campaign.
const char* kReadyIndex =
    "CREATE INDEX IF NOT EXISTS jobs_ready ON jobs(state, attempt = 0, seq);"
    "CREATE INDEX IF NOT EXISTS jobs_counts ON jobs(kind, state, duplicates)";

const char* kSchema = R"sql(
CREATE TABLE IF NOT EXISTS meta(
  key TEXT PRIMARY KEY,
  value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS campaign(
  id INTEGER PRIMARY KEY CHECK (id = 1),
  name TEXT NOT NULL,
  spec TEXT NOT NULL,
  hash TEXT NOT NULL,
  created REAL NOT NULL);
CREATE TABLE IF NOT EXISTS jobs(
  id TEXT PRIMARY KEY,
  seq INTEGER NOT NULL UNIQUE,
  kind TEXT NOT NULL CHECK (kind IN ('plan', 'train', 'bound')),
  descriptor TEXT NOT NULL,
  deps TEXT NOT NULL,
  state TEXT NOT NULL CHECK (state IN ('pending', 'assigned', 'running', 'done', 'failed')),
  attempt INTEGER NOT NULL DEFAULT 0,
  worker TEXT NOT NULL DEFAULT '',
  lease_deadline REAL NOT NULL DEFAULT 0,
  error TEXT NOT NULL DEFAULT '',
  duplicates INTEGER NOT NULL DEFAULT 0,
  created REAL NOT NULL,
  updated REAL NOT NULL,
  finished REAL NOT NULL DEFAULT 0);
CREATE INDEX IF NOT EXISTS jobs_by_state ON jobs(state, seq);
CREATE TABLE IF NOT EXISTS job_deps(
  job TEXT NOT NULL REFERENCES jobs(id),
  dep TEXT NOT NULL REFERENCES jobs(id),
  PRIMARY KEY (job, dep));
CREATE TABLE IF NOT EXISTS attempts(
  job TEXT NOT NULL REFERENCES jobs(id),
  attempt INTEGER NOT NULL,
  worker TEXT NOT NULL,
  assigned REAL NOT NULL,
  started REAL NOT NULL DEFAULT 0,
  ended REAL NOT NULL DEFAULT 0,
  outcome TEXT NOT NULL CHECK (outcome IN
    ('assigned', 'running', 'done', 'failed', 'expired', 'released', 'superseded')),
  error TEXT NOT NULL DEFAULT '',
  PRIMARY KEY (job, attempt));
CREATE TABLE IF NOT EXISTS results(
  job TEXT PRIMARY KEY REFERENCES jobs(id),
  attempt INTEGER NOT NULL,
  worker TEXT NOT NULL,
  payload TEXT NOT NULL,
  committed REAL NOT NULL);
CREATE TABLE IF NOT EXISTS datasets(
  id TEXT PRIMARY KEY REFERENCES jobs(id),
  content_hash TEXT NOT NULL,
  total_size INTEGER NOT NULL,
  chunk_count INTEGER NOT NULL,
  complete INTEGER NOT NULL DEFAULT 0,
  created REAL NOT NULL,
  completed REAL NOT NULL DEFAULT 0);
CREATE TABLE IF NOT EXISTS dataset_chunks(
  dataset TEXT NOT NULL REFERENCES datasets(id),
  idx INTEGER NOT NULL,
  data BLOB NOT NULL,
  PRIMARY KEY (dataset, idx));
CREATE TABLE IF NOT EXISTS events(
  seq INTEGER PRIMARY KEY AUTOINCREMENT,
  time REAL NOT NULL,
  kind TEXT NOT NULL,
  job TEXT NOT NULL DEFAULT '',
  worker TEXT NOT NULL DEFAULT '',
  message TEXT NOT NULL DEFAULT '');
)sql";

const char* kJobColumns =
    "id, seq, kind, descriptor, deps, state, attempt, worker, lease_deadline, error, duplicates, "
    "created, updated, finished";

// A JSON column of the ledger: text that is not JSON (a damaged row) is bad
// input naming the row, not an unexplained parse failure.
json stored_json(const std::string& text, const std::string& what) {
  try {
    return json::parse(text);
  } catch (const json::exception& e) {
    throw InputError("ledger: " + what + " is not valid JSON (" + e.what() + ")");
  }
}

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

bool all_finite(const json& j) {
  if (j.is_number_float()) return std::isfinite(j.get<double>());
  if (j.is_structured()) {
    for (const auto& v : j)
      if (!all_finite(v)) return false;
  }
  return true;
}

DatasetInfo read_dataset_info(const Stmt& s) {
  DatasetInfo d;
  d.id = s.text(0);
  d.content_hash = s.text(1);
  d.total_size = s.i64(2);
  d.chunk_count = s.i32(3);
  d.complete = s.i32(4) != 0;
  d.created = s.dbl(5);
  d.completed = s.dbl(6);
  d.chunks_stored = s.i32(7);
  return d;
}

const char* kDatasetQuery =
    "SELECT id, content_hash, total_size, chunk_count, complete, created, completed, "
    "(SELECT COUNT(*) FROM dataset_chunks c WHERE c.dataset = d.id) FROM datasets d";

// The chunks of `dataset` joined in order (whatever is stored).
std::vector<uint8_t> joined_chunks(sqlite3* db, const std::string& dataset, size_t reserve = 0) {
  std::vector<uint8_t> all;
  all.reserve(reserve);
  Stmt q(db, "SELECT data FROM dataset_chunks WHERE dataset = ? ORDER BY idx");
  q.bind(1, dataset);
  while (q.step()) {
    const auto b = q.blob(0);
    all.insert(all.end(), b.begin(), b.end());
  }
  return all;
}

// Size of chunk 0 of `dataset`, the chunk size of the dataset; 0 if absent.
int64_t first_chunk_size(sqlite3* db, const std::string& dataset) {
  Stmt q(db, "SELECT length(data) FROM dataset_chunks WHERE dataset = ? AND idx = 0");
  q.bind(1, dataset);
  return q.step() ? q.i64(0) : 0;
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

const char* outcome_name(ChunkOutcome o) {
  switch (o) {
    case ChunkOutcome::kStored:
      return "stored";
    case ChunkOutcome::kComplete:
      return "complete";
    case ChunkOutcome::kDuplicate:
      return "duplicate";
    case ChunkOutcome::kCorrupt:
      return "corrupt";
    case ChunkOutcome::kConflict:
      return "conflict";
    case ChunkOutcome::kUnknownDataset:
      return "unknown_dataset";
  }
  return "?";
}

Ledger::Ledger(std::string path, Clock clock) : path_(std::move(path)), clock_(std::move(clock)) {}

Ledger::~Ledger() {
  if (db_) {
    StatementCache::instance().forget(db_);
    sqlite3_close_v2(db_);
  }
}

double Ledger::now() const {
  if (clock_) return clock_();
  using namespace std::chrono;
  return duration<double>(system_clock::now().time_since_epoch()).count();
}

void Ledger::open_db(bool create) {
  const int flags = SQLITE_OPEN_READWRITE | (create ? SQLITE_OPEN_CREATE : 0) | SQLITE_OPEN_NOMUTEX;
  const int rc = sqlite3_open_v2(path_.c_str(), &db_, flags, nullptr);
  if (rc != SQLITE_OK)
    throw InputError(path_ +
                     ": cannot open ledger: " + (db_ ? sqlite3_errmsg(db_) : sqlite3_errstr(rc)));
  sqlite3_busy_timeout(db_, 10000);
  sqlite3_commit_hook(
      db_,
      [](void* n) {
        ++*static_cast<int64_t*>(n);
        return 0;  // go on with the commit
      },
      &commits_);
  sqlite3_extended_result_codes(db_, 0);
  try {
    exec(db_, "PRAGMA foreign_keys = ON");
    {
      Stmt s(db_, "PRAGMA journal_mode = WAL");
      if (!s.step() || s.text(0) != "wal")
        throw std::runtime_error(path_ + ": ledger: cannot switch to WAL mode");
    }
    exec(db_, "PRAGMA synchronous = FULL");
  } catch (const SqlError& e) {
    if (e.code() == SQLITE_NOTADB || e.code() == SQLITE_CORRUPT)
      throw InputError(path_ + ": not a tomsweep ledger (" + e.what() + ")");
    throw;
  }
}

void Ledger::load_or_store_spec(const json* spec) {
  Tx tx(db_, batch_open_);
  // A file that has tables but no meta table is some other database.
  std::set<std::string> tables;
  {
    Stmt s(db_, "SELECT name FROM sqlite_master WHERE type = 'table'");
    while (s.step()) tables.insert(s.text(0));
  }
  const bool has_meta = tables.count("meta") > 0;
  if (!tables.empty() && !has_meta)
    throw InputError(path_ + ": not a tomsweep ledger (no meta table)");
  // A ledger missing one of its tables (dropped or renamed by hand) would
  // fail later on some query with a bare SQL error.
  if (has_meta)
    for (const char* t : {"campaign", "jobs", "job_deps", "attempts", "results", "datasets",
                          "dataset_chunks", "events"})
      if (!tables.count(t))
        throw InputError(path_ + ": not a tomsweep ledger (no " + t + " table)");
  if (!has_meta) {
    if (!spec) throw InputError(path_ + ": not a tomsweep ledger (empty database)");
    exec(db_, kSchema);
    exec(db_, kReadyIndex);
    Stmt(db_, "INSERT INTO meta(key, value) VALUES ('schema', ?)")
        .bind(1, std::to_string(kLedgerSchema))
        .run();
  } else {
    {
      Stmt s(db_, "SELECT value FROM meta WHERE key = 'schema'");
      if (!s.step()) throw InputError(path_ + ": not a tomsweep ledger (no schema version)");
      if (s.text(0) != std::to_string(kLedgerSchema))
        throw InputError(path_ + ": ledger schema version " + s.text(0) + ", this tomsweep reads " +
                         std::to_string(kLedgerSchema));
    }
    if (spec) exec(db_, kReadyIndex);
  }
  Stmt q(db_, "SELECT name, spec, hash, created FROM campaign WHERE id = 1");
  if (q.step()) {
    const std::string name = q.text(0);
    json stored = stored_json(q.text(1), "campaign spec");
    if (spec) {
      const std::string hash = json_hash(*spec);
      if (hash != q.text(2)) {
        const auto changes = diff_specs(stored, *spec);
        std::string list;
        const size_t shown = std::min<size_t>(changes.size(), 8);
        for (size_t i = 0; i < shown; ++i) list += (i ? "; " : "") + changes[i];
        if (changes.size() > shown)
          list += "; and " + std::to_string(changes.size() - shown) + " more";
        throw InputError(
            path_ + ": ledger holds campaign '" + name +
            "' with a different spec; changed: " + (list.empty() ? "(formatting)" : list));
      }
    }
    spec_ = std::move(stored);
    spec_hash_ = q.text(2);
    started_ = q.dbl(3);
    created_ = false;
  } else {
    if (!spec) throw InputError(path_ + ": ledger holds no campaign");
    spec_ = *spec;
    spec_hash_ = json_hash(*spec);
    started_ = now();
    Stmt(db_, "INSERT INTO campaign(id, name, spec, hash, created) VALUES (1, ?, ?, ?, ?)")
        .bind(1, spec->value("name", std::string()))
        .bind(2, canonical_dump(*spec))
        .bind(3, spec_hash_)
        .bind(4, started_)
        .run();
    created_ = true;
  }
  tx.commit();
}

namespace {

std::string recover_hint(const std::string& path) {
  return "; its results log " + results_log_path(path) +
         " has every committed result: run "
         "`tomsweep recover --db " +
         path + "`";
}

// Opening failed on a file that has a results log beside it: the ledger is
// ours and damaged, not some other file given by mistake.
[[noreturn]] void rethrow_as_damage(const std::string& path, const std::exception& e) {
  std::string what = e.what();
  if (what.rfind(path + ": ", 0) == 0) what = what.substr(path.size() + 2);
  throw LedgerDamaged(path + ": ledger damaged (" + what + ")" + recover_hint(path));
}

// A ledger SQLite calls damaged with no results log beside it: nothing
// to recover from, so the file is bad input; any other SQL error is rethrown.
[[noreturn]] void throw_unrecoverable(const std::string& path, const SqlError& e) {
  if (e.code() != SQLITE_CORRUPT && e.code() != SQLITE_NOTADB) throw e;
  throw InputError(path + ": ledger damaged (" + e.what() +
                   "), and it has no results log beside it to recover from");
}

bool has_log(const std::string& path) {
  std::error_code ec;
  return std::filesystem::exists(results_log_path(path), ec);
}

uint64_t inode_of(const std::string& path, int64_t* size = nullptr) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return 0;
  if (size) *size = st.st_size;
  return static_cast<uint64_t>(st.st_ino);
}

}  // namespace

std::unique_ptr<Ledger> Ledger::open(const std::string& path, const json& spec, Clock clock) {
  if (!spec.is_object()) throw InputError(path + ": ledger spec must be a JSON object");
  if (const std::string why = path_lookup_problem(path); !why.empty())
    throw InputError(path + ": cannot open the ledger: " + why);
  std::error_code ec;
  if (!std::filesystem::exists(path, ec) && has_log(path)) {
    const LogContents log = read_results_log(results_log_path(path));
    if (!log.results.empty() || !log.datasets.empty())
      throw LedgerDamaged(path + ": ledger missing, but " + std::to_string(log.results.size()) +
                          " result(s) were committed to it" + recover_hint(path));
  }
  std::unique_ptr<Ledger> l(new Ledger(path, std::move(clock)));
  try {
    l->open_db(true);
    l->load_or_store_spec(&spec);
  } catch (const InputError& e) {
    if (!has_log(path) || std::string(e.what()).find("different spec") != std::string::npos) throw;
    rethrow_as_damage(path, e);
  } catch (const SqlError& e) {
    if (!has_log(path)) throw_unrecoverable(path, e);
    rethrow_as_damage(path, e);
  }
  if (l->created_) {
    l->append_log_locked({{"type", "campaign"},
                          {"name", spec.value("name", std::string())},
                          {"spec_hash", l->spec_hash_},
                          {"spec", spec}});
    l->results_seen_ = 0;
  }
  l->note_files_locked();
  return l;
}

namespace {

// The results log beside ledger `path`, checked to be of campaign `spec`.
LogContents read_log_to_recover(const std::string& path, const json& spec) {
  const std::string lp = results_log_path(path);
  LogContents log = read_results_log(lp);
  if (!log.exists) throw InputError(lp + ": no results log beside the ledger: nothing to recover");
  if (!log.header) throw InputError(lp + ": the results log has no campaign record");
  const std::string hash = json_hash(spec);
  if (log.header->value("spec_hash", "") != hash)
    throw InputError(lp + ": the results log is of campaign '" + log.header->value("name", "") +
                     "' (" + log.header->value("spec_hash", "") + "), not of the campaign given (" +
                     hash + ")");
  return log;
}

// Moves the damaged ledger and its -wal/-shm to PATH.damaged-N (the first
// free N), naming each in `rep`.
void move_damaged_aside(const std::string& path, RecoverReport& rep) {
  namespace fs = std::filesystem;
  std::error_code ec;
  int n = 1;
  while (fs::exists(path + ".damaged-" + std::to_string(n), ec)) ++n;
  const std::string aside = path + ".damaged-" + std::to_string(n);
  for (const char* suffix : {"", "-wal", "-shm"}) {
    const std::string from = path + suffix;
    if (!fs::exists(from, ec)) continue;
    fs::rename(from, aside + suffix, ec);
    if (ec) throw std::runtime_error(from + ": cannot move aside: " + ec.message());
    rep.moved.push_back(aside + suffix);
  }
}

// The bytes of a dataset copy that matches its log record `d`; empty if the
// copy is missing or does not verify.
std::vector<uint8_t> verified_copy(const std::string& fpath, const json& d) {
  const std::string content_hash = d.value("content_hash", "");
  const int64_t total = d.value("total_size", int64_t{-1});
  const int count = d.value("chunk_count", 0);
  const int64_t chunk = d.value("chunk_size", int64_t{0});
  std::ifstream in(fpath, std::ios::binary);
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                             std::istreambuf_iterator<char>());
  if (!in.good() && !in.eof()) bytes.clear();
  if (static_cast<int64_t>(bytes.size()) != total ||
      fnv1a64_hex(bytes.data(), bytes.size()) != content_hash || count < 1 || chunk < 1 ||
      (total + chunk - 1) / chunk != count)
    return {};
  return bytes;
}

// Inserts a complete dataset (its row and its chunks) at time `t`.
void insert_dataset(sqlite3* db, const json& d, const std::vector<uint8_t>& bytes, double t) {
  const std::string id = d.value("id", "");
  const int count = d.value("chunk_count", 0);
  const int64_t chunk = d.value("chunk_size", int64_t{0});
  Stmt(db,
       "INSERT INTO datasets(id, content_hash, total_size, chunk_count, complete, created, "
       "completed) VALUES (?, ?, ?, ?, 1, ?, ?)")
      .bind(1, id)
      .bind(2, d.value("content_hash", ""))
      .bind(3, d.value("total_size", int64_t{-1}))
      .bind(4, count)
      .bind(5, t)
      .bind(6, t)
      .run();
  for (int i = 0; i < count; ++i) {
    const size_t at = static_cast<size_t>(i) * static_cast<size_t>(chunk);
    const size_t len = std::min(static_cast<size_t>(chunk), bytes.size() - at);
    Stmt(db, "INSERT INTO dataset_chunks(dataset, idx, data) VALUES (?, ?, ?)")
        .bind(1, id)
        .bind(2, i)
        .bind_blob(3, bytes.data() + at, len)
        .run();
  }
}

// Restores every dataset of the log whose copy verifies and that belongs to
// a planner job (`kinds`: job -> kind); returns their ids.
std::set<std::string> restore_datasets(sqlite3* db, const std::string& path, const LogContents& log,
                                       const std::map<std::string, std::string>& kinds,
                                       const std::function<double()>& now, RecoverReport& rep) {
  std::set<std::string> datasets;
  for (const json& d : log.datasets) {
    const std::string id = d.value("id", "");
    if (datasets.count(id)) continue;
    const auto k = kinds.find(id);
    if (k == kinds.end() || k->second != "plan") {
      rep.skipped.push_back("dataset " + id + ": no planner job with this id in the campaign");
      continue;
    }
    const std::string fpath = dataset_copies_dir(path) + "/" + d.value("file", "");
    const std::vector<uint8_t> bytes = verified_copy(fpath, d);
    if (bytes.empty()) {
      rep.skipped.push_back("dataset " + id + ": copy " + fpath +
                            " missing or does not verify; its planner job runs again");
      continue;
    }
    insert_dataset(db, d, bytes, now());
    datasets.insert(id);
    ++rep.datasets;
  }
  return datasets;
}

// Inserts result record `r` (a results-log line) as the job's winning
// attempt and marks the job done.
void insert_result(sqlite3* db, const json& r) {
  const std::string job = r.value("job", "");
  const int attempt = r.value("attempt", 1);
  const std::string worker = r.value("worker", "");
  const double t = r.value("committed", 0.0);
  Stmt(db,
       "INSERT INTO attempts(job, attempt, worker, assigned, started, ended, outcome) "
       "VALUES (?, ?, ?, ?, ?, ?, 'done')")
      .bind(1, job)
      .bind(2, attempt)
      .bind(3, worker)
      .bind(4, t)
      .bind(5, t)
      .bind(6, t)
      .run();
  Stmt(db, "INSERT INTO results(job, attempt, worker, payload, committed) VALUES (?, ?, ?, ?, ?)")
      .bind(1, job)
      .bind(2, attempt)
      .bind(3, worker)
      .bind(4, canonical_dump(r.at("payload")))
      .bind(5, t)
      .run();
  Stmt(db,
       "UPDATE jobs SET state = 'done', attempt = ?, worker = ?, updated = ?, finished = ? "
       "WHERE id = ?")
      .bind(1, attempt)
      .bind(2, worker)
      .bind(3, t)
      .bind(4, t)
      .bind(5, job)
      .run();
}

// What restore_results did.
struct RestoredResults {
  std::set<std::string> jobs;  // jobs whose result was restored
  std::vector<json> dropped;   // "dropped" log records of results not restored
};

// Restores the first result of each job among `all` (the log's, then those
// only the damaged ledger had): skipped for a job not in the campaign, or a
// planner job whose dataset was not restored.
RestoredResults restore_results(sqlite3* db, const std::vector<const json*>& all,
                                const std::set<std::string>& in_log,
                                const std::map<std::string, std::string>& kinds,
                                const std::set<std::string>& datasets, RecoverReport& rep) {
  RestoredResults out;
  for (const json* rp : all) {
    const json& r = *rp;
    const std::string job = r.value("job", "");
    if (out.jobs.count(job)) continue;
    const auto k = kinds.find(job);
    if (k == kinds.end()) {
      rep.skipped.push_back("result of " + job + ": no such job in the campaign");
      continue;
    }
    if (k->second == "plan" && !datasets.count(job)) {
      rep.skipped.push_back("result of " + job + ": its dataset could not be restored");
      out.dropped.push_back({{"type", "dropped"}, {"job", job}, {"why", "dataset copy missing"}});
      continue;
    }
    insert_result(db, r);
    out.jobs.insert(job);
    ++rep.results;
    if (!in_log.count(job)) ++rep.extra_from_old;
  }
  return out;
}

// Whatever the damaged ledger at `path` can still give, as results-log
// records; nothing if it is gone or unreadable (the log is all there is).
std::vector<json> readable_results(const std::string& path) {
  std::vector<json> out;
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return out;
  try {
    auto old = Ledger::open_existing(path);
    for (const ResultRecord& r : old->results())
      out.push_back({{"type", "result"},
                     {"job", r.job},
                     {"attempt", r.attempt},
                     {"worker", r.worker},
                     {"payload", r.payload},
                     {"committed", r.committed}});
  } catch (const std::exception&) {
    // unreadable: the log is all there is
  }
  return out;
}

}  // namespace

RecoverReport Ledger::recover(const std::string& path, const json& spec,
                              const std::vector<Job>& jobs) {
  const LogContents log = read_log_to_recover(path, spec);
  RecoverReport rep;
  rep.torn_tail = log.torn_tail;
  for (const std::string& d : log.damaged) rep.skipped.push_back("damaged line " + d);
  const std::vector<json> old_results = readable_results(path);  // results only it may have
  move_damaged_aside(path, rep);
  std::unique_ptr<Ledger> l(new Ledger(path, {}));
  l->open_db(true);
  l->load_or_store_spec(&spec);
  l->insert_jobs(jobs);
  std::lock_guard<std::mutex> g(l->mu_);
  sqlite3* db = l->db_;
  Tx tx(db);
  std::map<std::string, std::string> kinds;  // job -> kind
  {
    Stmt s(db, "SELECT id, kind FROM jobs");
    while (s.step()) kinds[s.text(0)] = s.text(1);
  }
  const std::set<std::string> datasets = restore_datasets(
      db, path, log, kinds, [&] { return l->now(); }, rep);
  std::set<std::string> in_log;
  for (const json& r : log.results) in_log.insert(r.value("job", ""));
  std::vector<const json*> all;
  for (const json& r : log.results) all.push_back(&r);
  for (const json& r : old_results)
    if (!in_log.count(r.value("job", ""))) all.push_back(&r);
  const RestoredResults restored = restore_results(db, all, in_log, kinds, datasets, rep);
  l->event_locked("recovered", "", "",
                  std::to_string(rep.results) + " result(s) and " + std::to_string(rep.datasets) +
                      " dataset(s) restored from " + results_log_path(path));
  tx.commit();
  for (const json* rp : all)
    if (!in_log.count(rp->value("job", "")) && restored.jobs.count(rp->value("job", "")))
      l->append_log_locked(*rp);
  for (const json& d : restored.dropped)
    if (in_log.count(d.value("job", ""))) l->append_log_locked(d);
  return rep;
}

std::unique_ptr<Ledger> Ledger::open_existing(const std::string& path, Clock clock) {
  // A symlink loop is not "no such ledger file" (which exists() would say).
  if (const std::string why = path_lookup_problem(path); !why.empty())
    throw InputError(path + ": cannot open the ledger: " + why);
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    if (!std::filesystem::exists(path, ec) && has_log(path))
      throw LedgerDamaged(path + ": ledger missing" + recover_hint(path));
    if (std::filesystem::exists(path, ec))
      throw InputError(path + ": not a regular file, so not a ledger");
    throw InputError(path + ": no such ledger file");
  }
  // SQLite would turn an empty file into a fresh database: a reader must not
  // write to what it was asked to read.
  if (std::filesystem::file_size(path, ec) == 0 && !ec && !has_log(path))
    throw InputError(path + ": an empty file, not a ledger");
  std::unique_ptr<Ledger> l(new Ledger(path, std::move(clock)));
  try {
    l->open_db(false);
    l->load_or_store_spec(nullptr);
  } catch (const InputError& e) {
    if (!has_log(path)) throw;
    rethrow_as_damage(path, e);
  } catch (const SqlError& e) {
    if (!has_log(path)) throw_unrecoverable(path, e);
    rethrow_as_damage(path, e);
  }
  l->note_files_locked();
  return l;
}

std::string LedgerLock::this_holder() {
  char host[256] = {};
  gethostname(host, sizeof host - 1);
  return "host " + std::string(host) + " pid " + std::to_string(getpid());
}

std::shared_ptr<LedgerLock> LedgerLock::acquire(const std::string& ledger_path) {
  // This process's locks by the identity (device, inode) of their lock file:
  // every name of one ledger (relative or absolute, through a symlink, made
  // before or after the ledger file exists) finds the lock this process
  // already holds, where a second flock on a new descriptor would refuse it.
  // (A weakly_canonical key of a relative path changed once the file
  // appeared: 'run --db fresh.sqlite' refused itself, issue 28.)
  static std::mutex mu;
  static std::map<std::pair<dev_t, ino_t>, std::weak_ptr<LedgerLock>> held;
  std::lock_guard<std::mutex> g(mu);
  // A ledger path that cannot be looked up (a symlink loop) gets no lock file.
  if (const std::string why = path_lookup_problem(ledger_path); !why.empty())
    throw InputError(ledger_path + ": cannot create the ledger there (" + why + ")");
  const std::string lock_path = ledger_path + ".lock";
  const int fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) {
    // A folder that is not there, a path through a file, or a place this
    // user may not write is a bad --db; a full or failing disk is not.
    if (errno == ENOENT || errno == ENOTDIR || errno == EISDIR || errno == EACCES ||
        errno == EPERM || errno == EROFS || errno == ENAMETOOLONG || errno == ELOOP)
      throw InputError(ledger_path + ": cannot create the ledger there (" + lock_path + ": " +
                       std::strerror(errno) + ")");
    throw std::runtime_error(lock_path +
                             ": cannot create the ledger lock: " + std::strerror(errno));
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    const int err = errno;
    ::close(fd);
    throw std::runtime_error(lock_path + ": cannot stat the ledger lock: " + std::strerror(err));
  }
  const std::pair<dev_t, ino_t> key{st.st_dev, st.st_ino};
  if (auto l = held[key].lock()) {
    ::close(fd);  // this descriptor holds no lock: closing it releases nothing
    return l;
  }
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    char buf[512] = {};
    const ssize_t n = ::pread(fd, buf, sizeof buf - 1, 0);
    ::close(fd);
    std::string who = n > 0 ? std::string(buf, static_cast<size_t>(n)) : "unknown holder";
    while (!who.empty() && (who.back() == '\n' || who.back() == ' ')) who.pop_back();
    throw InputError(ledger_path + ": ledger in use by another coordinator (" + who + "; lock " +
                     lock_path + ")");
  }
  const std::string me = this_holder() + "\n";
  if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, me.data(), me.size(), 0) < 0) {
    // The lock itself is held; only the holder's name is missing.
  }
  std::shared_ptr<LedgerLock> l(new LedgerLock(fd));
  held[key] = l;
  return l;
}

LedgerLock::~LedgerLock() {
  if (fd_ >= 0) ::close(fd_);  // releases the flock
}

void Ledger::note_files_locked() {
  db_ino_ = inode_of(path_, &db_size_);
}

void Ledger::append_log_locked(const json& rec) {
  if (batch_open_) {
    batch_log_.push_back(rec);  // appended once the batch is committed
    return;
  }
  if (!log_) log_ = std::make_unique<ResultsLog>(results_log_path(path_));
  log_->append(rec);
}

void Ledger::begin_batch() {
  std::lock_guard<std::mutex> g(mu_);
  if (batch_open_) throw std::logic_error("ledger: begin_batch with a batch open");
  exec(db_, "BEGIN IMMEDIATE");
  batch_open_ = true;
}

void Ledger::commit_batch() {
  std::lock_guard<std::mutex> g(mu_);
  if (!batch_open_) throw std::logic_error("ledger: commit_batch without a batch");
  std::vector<json> records;
  records.swap(batch_log_);
  const int64_t results = std::exchange(batch_results_, 0);
  batch_open_ = false;
  if (sqlite3_get_autocommit(db_))
    throw std::runtime_error(path_ +
                             ": ledger: the batch was rolled back by an earlier error; "
                             "nothing of it was committed");
  try {
    exec(db_, "COMMIT");
  } catch (...) {
    sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
    throw;
  }
  if (results_seen_ >= 0) results_seen_ += results;
  if (!records.empty()) {
    if (!log_) log_ = std::make_unique<ResultsLog>(results_log_path(path_));
    log_->append(records);
  }
}

void Ledger::abort_batch() {
  std::lock_guard<std::mutex> g(mu_);
  if (!batch_open_) return;
  batch_open_ = false;
  batch_log_.clear();
  batch_results_ = 0;
  if (!sqlite3_get_autocommit(db_)) sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
}

bool Ledger::in_batch() const {
  std::lock_guard<std::mutex> g(mu_);
  return batch_open_;
}

int64_t Ledger::commits() const {
  std::lock_guard<std::mutex> g(mu_);
  return commits_;
}

LedgerBatch::LedgerBatch(Ledger& ledger) : ledger_(ledger) {
  ledger_.begin_batch();
}

LedgerBatch::~LedgerBatch() {
  if (!done_) ledger_.abort_batch();
}

void LedgerBatch::commit() {
  done_ = true;
  ledger_.commit_batch();
}

void Ledger::log_dataset_locked(const std::string& id, const std::string& hash, int64_t size,
                                int chunk_count, int64_t chunk_size,
                                const std::vector<uint8_t>& bytes) {
  const std::string dir = dataset_copies_dir(path_);
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec)
    throw std::runtime_error(dir + ": cannot create the dataset copies folder: " + ec.message());
  const std::string file = id + "-" + hash + ".tsds";
  write_file_atomically(dir + "/" + file, bytes);
  append_log_locked({{"type", "dataset"},
                     {"id", id},
                     {"content_hash", hash},
                     {"total_size", size},
                     {"chunk_count", chunk_count},
                     {"chunk_size", chunk_size},
                     {"file", file}});
}

namespace {

// Why the ledger's structure is damaged: PRAGMA quick_check, the meta row
// and the campaign row of `spec_hash`; "" if it is not.
std::string structure_problem(sqlite3* db, const std::string& spec_hash) {
  {
    Stmt s(db, "PRAGMA quick_check");
    std::string first;
    while (s.step())
      if (first.empty()) first = s.text(0);
    if (first != "ok") return "quick_check: " + first;
  }
  {
    Stmt s(db, "SELECT value FROM meta WHERE key = 'schema'");
    if (!s.step() || s.text(0) != std::to_string(kLedgerSchema)) return "meta row lost";
  }
  Stmt s(db, "SELECT hash FROM campaign WHERE id = 1");
  if (!s.step() || s.text(0) != spec_hash) return "campaign row lost";
  return "";
}

// What a ledger has committed, as the results log would hold it.
struct Committed {
  std::set<std::string> jobs;                  // jobs with a result
  std::vector<json> results;                   // results-log records, in commit order
  std::vector<std::string> complete_datasets;  // in order of creation
};

Committed committed_of(sqlite3* db) {
  Committed c;
  Stmt s(db, "SELECT job, attempt, worker, payload, committed FROM results ORDER BY rowid");
  while (s.step()) {
    c.jobs.insert(s.text(0));
    c.results.push_back({{"type", "result"},
                         {"job", s.text(0)},
                         {"attempt", s.i32(1)},
                         {"worker", s.text(2)},
                         {"payload", stored_json(s.text(3), "result of job " + s.text(0))},
                         {"committed", s.dbl(4)}});
  }
  Stmt d(db, "SELECT id FROM datasets WHERE complete = 1 ORDER BY rowid");
  while (d.step()) c.complete_datasets.push_back(d.text(0));
  return c;
}

// A complete dataset of the ledger, whole, with its metadata.
struct StoredDataset {
  std::string content_hash;
  int64_t total_size = 0;
  int chunk_count = 0;
  int64_t chunk_size = 0;  // of chunk 0
  std::vector<uint8_t> bytes;
};

StoredDataset stored_dataset(sqlite3* db, const std::string& id) {
  StoredDataset d;
  Stmt q(db, "SELECT content_hash, total_size, chunk_count FROM datasets WHERE id = ?");
  q.bind(1, id);
  q.step();
  d.content_hash = q.text(0);
  d.total_size = q.i64(1);
  d.chunk_count = q.i32(2);
  d.chunk_size = first_chunk_size(db, id);
  d.bytes = joined_chunks(db, id);
  return d;
}

}  // namespace

void Ledger::check_integrity() {
  std::lock_guard<std::mutex> g(mu_);
  auto damaged = [&](const std::string& why) -> LedgerDamaged {
    // Leave the damaged file (and its -wal) as they are for recover: no
    // checkpoint into it when this connection closes.
    sqlite3_db_config(db_, SQLITE_DBCONFIG_NO_CKPT_ON_CLOSE, 1, nullptr);
    return LedgerDamaged(path_ + ": ledger damaged (" + why + ")" + recover_hint(path_));
  };
  Committed have;
  try {
    if (const std::string why = structure_problem(db_, spec_hash_); !why.empty())
      throw damaged(why);
    have = committed_of(db_);
  } catch (const SqlError& e) {
    throw damaged(e.what());
  }
  const LogContents log = read_results_log(results_log_path(path_));
  if (log.header && log.header->value("spec_hash", "") != spec_hash_)
    throw InputError(results_log_path(path_) + ": results log of another campaign ('" +
                     log.header->value("name", "") + "', " + log.header->value("spec_hash", "") +
                     "); move it away or use another --db");
  std::set<std::string> in_log;
  int missing = 0;
  for (const json& r : log.results) {
    const std::string job = r.value("job", "");
    in_log.insert(job);
    if (!have.jobs.count(job)) ++missing;
  }
  if (missing > 0)
    throw damaged("it went backwards: " + std::to_string(missing) +
                  " committed result(s) of the results log are missing, " +
                  std::to_string(have.jobs.size()) + " in the ledger");
  repair_log_locked(log, in_log, have.complete_datasets, have.results);
  results_seen_ = static_cast<int64_t>(have.jobs.size());
}

// Appends to the results log what it lacks: its header, and the datasets and
// results committed after its last append (a crash between the two).
void Ledger::repair_log_locked(const LogContents& log, const std::set<std::string>& logged_results,
                               const std::vector<std::string>& complete_datasets,
                               const std::vector<json>& results) {
  if (!log.header)
    append_log_locked({{"type", "campaign"},
                       {"name", spec_.value("name", std::string())},
                       {"spec_hash", spec_hash_},
                       {"spec", spec_}});
  std::set<std::string> logged_datasets;
  for (const json& d : log.datasets) logged_datasets.insert(d.value("id", ""));
  for (const std::string& id : complete_datasets) {
    if (logged_datasets.count(id)) continue;
    const StoredDataset d = stored_dataset(db_, id);
    log_dataset_locked(id, d.content_hash, d.total_size, d.chunk_count, d.chunk_size, d.bytes);
  }
  for (const json& r : results)
    if (!logged_results.count(r["job"].get<std::string>())) append_log_locked(r);
}

void Ledger::check_alive() {
  std::lock_guard<std::mutex> g(mu_);
  auto damaged = [&](const std::string& why) -> LedgerDamaged {
    sqlite3_db_config(db_, SQLITE_DBCONFIG_NO_CKPT_ON_CLOSE, 1, nullptr);
    return LedgerDamaged(path_ + ": ledger damaged while in use (" + why + ")");
  };
  int64_t size = 0;
  const uint64_t ino = inode_of(path_, &size);
  if (ino == 0) throw damaged("the file was deleted" + recover_hint(path_));
  if (ino != db_ino_) throw damaged("the file was replaced" + recover_hint(path_));
  if (size < db_size_)
    throw damaged("the file shrank from " + std::to_string(db_size_) + " to " +
                  std::to_string(size) + " bytes" + recover_hint(path_));
  db_size_ = size;
  if (size > 0) {
    // Extended with zeros, or overwritten from the start: no SQLite header.
    // Read through SQLite's own descriptor: opening and closing the file
    // here would drop this process's POSIX locks on it, and another
    // process's connection could then checkpoint and delete the -wal under
    // us (its commits then invisible to everyone else).
    char magic[16] = {};
    sqlite3_file* f = nullptr;
    if (sqlite3_file_control(db_, "main", SQLITE_FCNTL_FILE_POINTER, &f) == SQLITE_OK && f &&
        f->pMethods && f->pMethods->xRead(f, magic, sizeof magic, 0) == SQLITE_OK &&
        std::memcmp(magic, "SQLite format 3", 16) != 0)
      throw damaged("its SQLite header is gone" + recover_hint(path_));
  }
  // While this connection is open SQLite never removes the -wal (it holds a
  // shared lock that the last connection's close needs to take exclusively),
  // so a missing -wal was deleted behind its back. This connection still has
  // the unlinked file open: copy its commits into the main file, then stop.
  if (inode_of(path_ + "-wal") == 0) {
    std::string saved = "its commits could not be saved";
    try {
      exec(db_, "PRAGMA wal_checkpoint(FULL)");
      saved = "its commits were copied into the ledger file; start again";
    } catch (const std::exception& e) {
      saved += std::string(": ") + e.what();
    }
    throw damaged(path_ + "-wal was deleted; " + saved);
  }
  try {
    {
      Stmt s(db_, "SELECT value FROM meta WHERE key = 'schema'");
      if (!s.step() || s.text(0) != std::to_string(kLedgerSchema))
        throw damaged("meta row lost" + recover_hint(path_));
    }
    Stmt s(db_, "SELECT COUNT(*) FROM results");
    s.step();
    const int64_t n = s.i64(0);
    if (results_seen_ >= 0 && n < results_seen_)
      throw damaged("it went backwards: " + std::to_string(n) + " results, " +
                    std::to_string(results_seen_) + " before" + recover_hint(path_));
    results_seen_ = n;
  } catch (const SqlError& e) {
    throw damaged(std::string(e.what()) + recover_hint(path_));
  }
}

void Ledger::event_locked(const std::string& kind, const std::string& job,
                          const std::string& worker, const std::string& message) {
  Stmt(db_, "INSERT INTO events(time, kind, job, worker, message) VALUES (?, ?, ?, ?, ?)")
      .bind(1, now())
      .bind(2, kind)
      .bind(3, job)
      .bind(4, worker)
      .bind(5, message)
      .run();
}

void Ledger::log_event(const std::string& kind, const std::string& job, const std::string& worker,
                       const std::string& message) {
  std::lock_guard<std::mutex> g(mu_);
  Tx tx(db_, batch_open_);
  event_locked(kind, job, worker, message);
  tx.commit();
}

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
    if (j.id != job_id(j.descriptor))
      throw InputError("job " + j.id + ": id does not match its descriptor (expected " +
                       job_id(j.descriptor) + ")");
    if (j.descriptor.value("kind", "") != kind_name(j.kind))
      throw InputError("job " + j.id + ": kind does not match its descriptor");
    Stmt q(db_, "SELECT descriptor FROM jobs WHERE id = ?");
    q.bind(1, j.id);
    if (q.step()) {
      if (q.text(0) != canonical_dump(j.descriptor))
        throw InputError("job " + j.id + ": already in the ledger with a different descriptor");
      continue;
    }
    Stmt(db_,
         "INSERT INTO jobs(id, seq, kind, descriptor, deps, state, created, updated) "
         "VALUES (?, ?, ?, ?, ?, 'pending', ?, ?)")
        .bind(1, j.id)
        .bind(2, ++seq)
        .bind(3, kind_name(j.kind))
        .bind(4, canonical_dump(j.descriptor))
        .bind(5, json(j.deps).dump())
        .bind(6, t)
        .bind(7, t)
        .run();
    inserted.push_back(&j);
  }
  for (const Job* j : inserted) {
    for (const std::string& d : j->deps) {
      if (!batch.count(d)) {
        Stmt q(db_, "SELECT 1 FROM jobs WHERE id = ?");
        q.bind(1, d);
        if (!q.step()) throw InputError("job " + j->id + ": depends on unknown job " + d);
      }
      Stmt(db_, "INSERT OR IGNORE INTO job_deps(job, dep) VALUES (?, ?)")
          .bind(1, j->id)
          .bind(2, d)
          .run();
    }
  }
  tx.commit();
  return static_cast<int>(inserted.size());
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
          "  SELECT 1 FROM job_deps d JOIN jobs x ON x.id = d.dep"
          "  WHERE d.job = j.id AND x.state != 'done') "
          "ORDER BY attempt = 0, seq LIMIT ?")  // handed-back jobs first
             .c_str());
  s.bind(1, limit > static_cast<size_t>(INT64_MAX) ? INT64_MAX : static_cast<int64_t>(limit));
  std::vector<std::string> out;
  while (s.step()) out.push_back(s.text(0));
  return out;
}

std::optional<Assignment> Ledger::assign(const std::string& job, const std::string& worker,
                                         double lease_seconds) {
  std::lock_guard<std::mutex> g(mu_);
  Tx tx(db_, batch_open_);
  Stmt q(
      db_,
      "SELECT attempt, (SELECT COUNT(*) FROM job_deps d JOIN jobs x ON x.id = d.dep"
      "  WHERE d.job = j.id AND x.state != 'done') FROM jobs j WHERE id = ? AND state = 'pending'");
  q.bind(1, job);
  if (!q.step() || q.i64(1) != 0) return std::nullopt;
  Assignment a;
  a.job = job;
  a.attempt = q.i32(0) + 1;
  a.worker = worker;
  const double t = now();
  a.lease_deadline = t + lease_seconds;
  Stmt(db_,
       "UPDATE jobs SET state = 'assigned', attempt = ?, worker = ?, lease_deadline = ?, updated = "
       "? "
       "WHERE id = ?")
      .bind(1, a.attempt)
      .bind(2, worker)
      .bind(3, a.lease_deadline)
      .bind(4, t)
      .bind(5, job)
      .run();
  Stmt(db_,
       "INSERT INTO attempts(job, attempt, worker, assigned, outcome) VALUES (?, ?, ?, ?, "
       "'assigned')")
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
  const double t = now();
  Stmt u(db_,
         "UPDATE jobs SET state = 'running', lease_deadline = ?, updated = ? "
         "WHERE id = ? AND attempt = ? AND worker = ? AND state IN ('assigned', 'running')");
  u.bind(1, t + lease_seconds).bind(2, t).bind(3, job).bind(4, attempt).bind(5, worker).run();
  if (sqlite3_changes(db_) == 0) return false;
  Stmt(db_,
       "UPDATE attempts SET outcome = 'running', started = ? WHERE job = ? AND attempt = ? "
       "AND outcome = 'assigned'")
      .bind(1, t)
      .bind(2, job)
      .bind(3, attempt)
      .run();
  tx.commit();
  return true;
}

bool Ledger::renew_lease(const std::string& job, int attempt, const std::string& worker,
                         double lease_seconds) {
  std::lock_guard<std::mutex> g(mu_);
  RelaxedSync relaxed(db_);
  Tx tx(db_, batch_open_);
  const double t = now();
  Stmt u(db_,
         "UPDATE jobs SET lease_deadline = ?, updated = ? "
         "WHERE id = ? AND attempt = ? AND worker = ? AND state IN ('assigned', 'running')");
  u.bind(1, t + lease_seconds).bind(2, t).bind(3, job).bind(4, attempt).bind(5, worker).run();
  const bool ok = sqlite3_changes(db_) > 0;
  tx.commit();
  return ok;
}

namespace {

// Attempts of `job` since its last `tomsweep retry` that were job faults
// (lost = false: outcome failed) or infrastructure faults (lost = true: lease
// expired or worker lost; an interrupted run counts as neither).
int attempts_since_retry(sqlite3* db, const std::string& job, bool lost) {
  const std::string sql =
      std::string("SELECT COUNT(*) FROM attempts WHERE job = ?1 AND ") +
      (lost ? "outcome IN ('expired', 'released') AND error NOT LIKE 'interrupted%'"
            : "outcome = 'failed'") +
      " AND attempt > (SELECT COALESCE(MAX(CAST(message AS INTEGER)), 0) FROM events"
      " WHERE kind = 'retried' AND job = ?1)";
  Stmt s(db, sql.c_str());
  s.bind(1, job);
  s.step();
  return s.i32(0);
}

}  // namespace

std::vector<std::string> Ledger::expire_locked(const std::string& where, const std::string& worker,
                                               int max_lost, const char* reason) {
  Tx tx(db_, batch_open_);
  const double t = now();
  const std::string why = reason;
  const bool interrupted = why == "interrupted";
  struct Open {
    std::string id, worker;
    int attempt;
  };
  std::vector<Open> open;
  {
    Stmt s(db_,
           ("SELECT id, attempt, worker FROM jobs WHERE state IN ('assigned', 'running') AND " +
            where + " ORDER BY seq")
               .c_str());
    if (where.find('?') != std::string::npos) {
      if (worker.empty())
        s.bind(1, t);
      else
        s.bind(1, worker);
    }
    while (s.step()) open.push_back({s.text(0), s.text(2), s.i32(1)});
  }
  std::vector<std::string> out;
  for (const Open& o : open) {
    std::string error = std::string(why == "expired" ? "lease expired"
                                    : interrupted    ? "interrupted"
                                                     : "worker lost") +
                        " on attempt " + std::to_string(o.attempt) + " (worker " + o.worker + ")";
    Stmt(db_, "UPDATE attempts SET outcome = ?, ended = ?, error = ? WHERE job = ? AND attempt = ?")
        .bind(1, interrupted ? "released" : reason)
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
    event_locked(give_up ? "job_failed" : (std::string("lease_") + reason), o.id, o.worker, error);
    out.push_back(o.id);
  }
  tx.commit();
  return out;
}

std::vector<std::string> Ledger::expire_leases(int max_lost) {
  std::lock_guard<std::mutex> g(mu_);
  return expire_locked("lease_deadline < ?", "", max_lost, "expired");
}

std::vector<std::string> Ledger::release_worker(const std::string& worker, int max_lost) {
  std::lock_guard<std::mutex> g(mu_);
  if (worker.empty()) return {};
  return expire_locked("worker = ?", worker, max_lost, "released");
}

std::vector<std::string> Ledger::release_interrupted() {
  std::lock_guard<std::mutex> g(mu_);
  return expire_locked("1", "", 0, "interrupted");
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
    // The message starts with the attempt number: attempts up to it no
    // longer count towards either limit (attempts_since_retry).
    event_locked("retried", id, "",
                 std::to_string(q.i32(1)) +
                     ": put back by tomsweep retry; it had failed with: " + q.text(2));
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
  const int n = sqlite3_changes(db_);
  tx.commit();
  return n;
}

RecordOutcome Ledger::record_result(const std::string& job, int attempt, const std::string& worker,
                                    const json& payload) {
  std::lock_guard<std::mutex> g(mu_);
  Tx tx(db_, batch_open_);
  auto reject = [&](RecordOutcome o, const std::string& why) {
    event_locked(
        o == RecordOutcome::kDuplicate ? "duplicate_result" : "rejected_result", job, worker,
        std::string(outcome_name(o)) + ": attempt " + std::to_string(attempt) + ": " + why);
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
  tx.commit();
  if (batch_open_)
    ++batch_results_;
  else if (results_seen_ >= 0)
    ++results_seen_;
  append_log_locked({{"type", "result"},
                     {"job", job},
                     {"attempt", attempt},
                     {"worker", worker},
                     {"payload", payload},
                     {"committed", t}});
  return RecordOutcome::kAccepted;
}

FailOutcome Ledger::fail(const std::string& job, int attempt, const std::string& worker,
                         const std::string& error, int max_attempts) {
  std::lock_guard<std::mutex> g(mu_);
  Tx tx(db_, batch_open_);
  {
    Stmt q(db_,
           "SELECT 1 FROM jobs WHERE id = ? AND attempt = ? AND worker = ? "
           "AND state IN ('assigned', 'running')");
    q.bind(1, job).bind(2, attempt).bind(3, worker);
    if (!q.step()) {
      event_locked("ignored_failure", job, worker,
                   "attempt " + std::to_string(attempt) + ": " + error);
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
  event_locked(give_up ? "job_failed" : "attempt_failed", job, worker,
               "attempt " + std::to_string(attempt) + ": " + error);
  tx.commit();
  return give_up ? FailOutcome::kFailed : FailOutcome::kRetry;
}

LedgerCounts Ledger::counts() const {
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
    Stmt s(db_, "SELECT COUNT(*) FROM events WHERE kind LIKE 'rejected\\_%' ESCAPE '\\'");
    s.step();
    c.rejected = s.i32(0);
  }
  return c;
}

std::vector<ResultRecord> Ledger::results(std::optional<JobKind> kind) const {
  std::lock_guard<std::mutex> g(mu_);
  Stmt s(db_,
         "SELECT r.job, j.kind, j.descriptor, r.attempt, r.worker, r.payload, r.committed "
         "FROM results r JOIN jobs j ON j.id = r.job WHERE ? = '' OR j.kind = ? ORDER BY j.seq");
  const std::string k = kind ? kind_name(*kind) : "";
  s.bind(1, k).bind(2, k);
  std::vector<ResultRecord> out;
  while (s.step()) {
    ResultRecord r;
    r.job = s.text(0);
    r.kind = parse_kind(s.text(1));
    r.descriptor = stored_json(s.text(2), "job " + r.job + ": descriptor");
    r.attempt = s.i32(3);
    r.worker = s.text(4);
    r.payload = stored_json(s.text(5), "result of job " + r.job);
    r.committed = s.dbl(6);
    out.push_back(std::move(r));
  }
  return out;
}

std::optional<ResultRecord> Ledger::result(const std::string& job) const {
  std::lock_guard<std::mutex> g(mu_);
  Stmt s(db_,
         "SELECT r.job, j.kind, j.descriptor, r.attempt, r.worker, r.payload, r.committed "
         "FROM results r JOIN jobs j ON j.id = r.job WHERE r.job = ?");
  s.bind(1, job);
  if (!s.step()) return std::nullopt;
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

namespace {

// What one step of storing a chunk decided: nothing (go on), or the outcome,
// with why for a rejection.
struct ChunkStep {
  std::optional<ChunkOutcome> outcome;
  std::string why;
};

// Checks a chunk's metadata against the dataset's row: creates the row for
// a first chunk, replaces metadata that no stored chunk has used yet.
ChunkStep check_dataset_row(sqlite3* db, const std::string& dataset,
                            const std::string& content_hash, int64_t total_size, int chunk_count,
                            double t) {
  Stmt q(db,
         "SELECT content_hash, total_size, chunk_count, complete, "
         "(SELECT COUNT(*) FROM dataset_chunks WHERE dataset = d.id) FROM datasets d WHERE id = ?");
  q.bind(1, dataset);
  if (!q.step()) {
    Stmt(db,
         "INSERT INTO datasets(id, content_hash, total_size, chunk_count, created) VALUES (?, ?, "
         "?, ?, ?)")
        .bind(1, dataset)
        .bind(2, content_hash)
        .bind(3, total_size)
        .bind(4, chunk_count)
        .bind(5, t)
        .run();
    return {};
  }
  const bool same = q.text(0) == content_hash && q.i64(1) == total_size && q.i32(2) == chunk_count;
  if (q.i32(3) != 0) {
    if (!same) return {ChunkOutcome::kConflict, "differs from the complete dataset stored"};
    return {ChunkOutcome::kDuplicate, ""};
  }
  if (same) return {};
  if (q.i32(4) > 0) return {ChunkOutcome::kConflict, "metadata differs from stored chunks"};
  Stmt(db, "UPDATE datasets SET content_hash = ?, total_size = ?, chunk_count = ? WHERE id = ?")
      .bind(1, content_hash)
      .bind(2, total_size)
      .bind(3, chunk_count)
      .bind(4, dataset)
      .run();
  return {};
}

// A chunk stored before with the same index: a duplicate if the bytes are
// the same, a conflict if not.
ChunkStep check_stored_chunk(sqlite3* db, const std::string& dataset, int index,
                             const uint8_t* data, size_t size) {
  Stmt q(db, "SELECT data FROM dataset_chunks WHERE dataset = ? AND idx = ?");
  q.bind(1, dataset).bind(2, index);
  if (!q.step()) return {};
  const auto stored = q.blob(0);
  if (stored.size() == size && std::equal(stored.begin(), stored.end(), data))
    return {ChunkOutcome::kDuplicate, ""};
  return {ChunkOutcome::kConflict, "bytes differ from the chunk stored"};
}

int chunks_stored(sqlite3* db, const std::string& dataset) {
  Stmt q(db, "SELECT COUNT(*) FROM dataset_chunks WHERE dataset = ?");
  q.bind(1, dataset);
  q.step();
  return q.i32(0);
}

}  // namespace

ChunkOutcome Ledger::store_dataset_chunk(const std::string& dataset,
                                         const std::string& content_hash, int64_t total_size,
                                         int chunk_count, int index, const uint8_t* data,
                                         size_t size) {
  std::lock_guard<std::mutex> g(mu_);
  Tx tx(db_, batch_open_);
  const std::string where = "chunk " + std::to_string(index) + "/" + std::to_string(chunk_count);
  auto reject = [&](ChunkOutcome o, const std::string& why) {
    event_locked(o == ChunkOutcome::kCorrupt ? "dataset_corrupt" : "rejected_chunk", dataset, "",
                 std::string(outcome_name(o)) + ": " + where + ": " + why);
    tx.commit();
    return o;
  };
  auto settle = [&](const ChunkStep& step) {
    if (!step.why.empty()) return reject(*step.outcome, step.why);
    tx.commit();
    return *step.outcome;
  };
  {
    Stmt q(db_, "SELECT 1 FROM jobs WHERE id = ? AND kind = 'plan'");
    q.bind(1, dataset);
    if (!q.step()) return reject(ChunkOutcome::kUnknownDataset, "no planner job with this id");
  }
  if (chunk_count < 1 || index < 0 || index >= chunk_count || total_size < 0 ||
      static_cast<int64_t>(size) > total_size || content_hash.empty())
    return reject(ChunkOutcome::kConflict, "malformed chunk header");
  const double t = now();
  if (const ChunkStep step =
          check_dataset_row(db_, dataset, content_hash, total_size, chunk_count, t);
      step.outcome)
    return settle(step);
  if (const ChunkStep step = check_stored_chunk(db_, dataset, index, data, size); step.outcome)
    return settle(step);
  Stmt(db_, "INSERT INTO dataset_chunks(dataset, idx, data) VALUES (?, ?, ?)")
      .bind(1, dataset)
      .bind(2, index)
      .bind_blob(3, data, size)
      .run();
  if (chunks_stored(db_, dataset) < chunk_count) {
    tx.commit();
    return ChunkOutcome::kStored;
  }
  const std::vector<uint8_t> all = joined_chunks(db_, dataset, static_cast<size_t>(total_size));
  const std::string got = fnv1a64_hex(all.data(), all.size());
  if (static_cast<int64_t>(all.size()) != total_size || got != content_hash) {
    Stmt(db_, "DELETE FROM dataset_chunks WHERE dataset = ?").bind(1, dataset).run();
    return reject(ChunkOutcome::kCorrupt, "joined " + std::to_string(all.size()) +
                                              " bytes with hash " + got + ", expected " +
                                              std::to_string(total_size) + " bytes with hash " +
                                              content_hash + "; chunks dropped");
  }
  Stmt(db_, "UPDATE datasets SET complete = 1, completed = ? WHERE id = ?")
      .bind(1, t)
      .bind(2, dataset)
      .run();
  const int64_t chunk_size = first_chunk_size(db_, dataset);
  tx.commit();
  log_dataset_locked(dataset, content_hash, total_size, chunk_count, chunk_size, all);
  return ChunkOutcome::kComplete;
}

std::optional<DatasetInfo> Ledger::dataset_info(const std::string& dataset) const {
  std::lock_guard<std::mutex> g(mu_);
  Stmt s(db_, (std::string(kDatasetQuery) + " WHERE id = ?").c_str());
  s.bind(1, dataset);
  if (!s.step()) return std::nullopt;
  return read_dataset_info(s);
}

std::vector<DatasetInfo> Ledger::datasets() const {
  std::lock_guard<std::mutex> g(mu_);
  Stmt s(db_, (std::string(kDatasetQuery) + " ORDER BY (SELECT seq FROM jobs WHERE jobs.id = d.id)")
                  .c_str());
  std::vector<DatasetInfo> out;
  while (s.step()) out.push_back(read_dataset_info(s));
  return out;
}

std::optional<std::vector<uint8_t>> Ledger::dataset_chunk(const std::string& dataset,
                                                          int index) const {
  std::lock_guard<std::mutex> g(mu_);
  Stmt s(db_, "SELECT data FROM dataset_chunks WHERE dataset = ? AND idx = ?");
  s.bind(1, dataset).bind(2, index);
  if (!s.step()) return std::nullopt;
  return s.blob(0);
}

std::optional<std::vector<uint8_t>> Ledger::load_dataset(const std::string& dataset) const {
  std::lock_guard<std::mutex> g(mu_);
  {
    Stmt q(db_, "SELECT complete FROM datasets WHERE id = ?");
    q.bind(1, dataset);
    if (!q.step() || q.i32(0) == 0) return std::nullopt;
  }
  return joined_chunks(db_, dataset);
}

std::vector<Event> Ledger::events(size_t limit, const std::string& kind) const {
  std::lock_guard<std::mutex> g(mu_);
  Stmt s(db_,
         "SELECT seq, time, kind, job, worker, message FROM events WHERE ? = '' OR kind = ? "
         "ORDER BY seq DESC LIMIT ?");
  s.bind(1, kind).bind(2, kind).bind(
      3, limit > static_cast<size_t>(INT64_MAX) ? INT64_MAX : static_cast<int64_t>(limit));
  std::vector<Event> out;
  while (s.step()) out.push_back({s.i64(0), s.dbl(1), s.text(2), s.text(3), s.text(4), s.text(5)});
  std::reverse(out.begin(), out.end());
  return out;
}

}  // namespace tom::coord
