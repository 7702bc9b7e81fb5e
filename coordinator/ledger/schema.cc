// The ledger's tables (docs/campaigns.md "Tables"), its version and the
// migrations of older versions.
#include <set>
#include <string>

#include "coordinator/ledger/ledger_internal.h"
#include "sim/base/error.h"

namespace tom::coord::internal {

namespace {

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

// kLedgerSchema's tables. jobs.deps (a JSON array, in the campaign's order)
// is the one copy of the dependency edges: the ready query reads it with
// json_each.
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
  message TEXT NOT NULL DEFAULT '',
  attempt INTEGER NOT NULL DEFAULT 0);
)sql";

// Schema 1 -> 2. The attempt a "retried" event put back was the number its
// message started with ("3: put back by tomsweep retry; ..."): it moves to
// the new column, the message stays as written. job_deps held the same edges
// as jobs.deps (both written by one insert_jobs transaction).
const char* kMigrate1To2 = R"sql(
ALTER TABLE events ADD COLUMN attempt INTEGER NOT NULL DEFAULT 0;
UPDATE events SET attempt = CAST(message AS INTEGER) WHERE kind = 'retried';
DROP TABLE IF EXISTS job_deps;
UPDATE meta SET value = '2' WHERE key = 'schema';
)sql";

// Tables every version has.
constexpr const char* kTables[] = {"campaign", "jobs",           "attempts", "results",
                                   "datasets", "dataset_chunks", "events"};

std::set<std::string> table_names(sqlite3* db) {
  std::set<std::string> tables;
  Stmt s(db, "SELECT name FROM sqlite_master WHERE type = 'table'");
  while (s.step()) tables.insert(s.text(0));
  return tables;
}

// The stored version as a number; 0 if it is not one.
int version_number(const std::string& text) {
  if (text.empty() || text.size() > 6 || text.find_first_not_of("0123456789") != std::string::npos)
    return 0;
  return std::stoi(text);
}

}  // namespace

std::optional<std::string> stored_schema(sqlite3* db) {
  Stmt s(db, "SELECT value FROM meta WHERE key = 'schema'");
  if (!s.step()) return std::nullopt;
  return s.text(0);
}

std::optional<Problem> schema_problem(sqlite3* db) {
  const auto v = stored_schema(db);
  if (!v || *v != std::to_string(kLedgerSchema)) return Problem{"meta row lost"};
  return std::nullopt;
}

void prepare_schema(sqlite3* db, const std::string& path, bool coordinator) {
  const std::set<std::string> tables = table_names(db);
  if (tables.empty() && coordinator) {
    exec(db, kSchema);
    exec(db, kReadyIndex);
    Stmt(db, "INSERT INTO meta(key, value) VALUES ('schema', ?)")
        .bind(1, std::to_string(kLedgerSchema))
        .run();
    return;
  }
  // A file that has tables but no meta table is some other database.
  if (!tables.count("meta"))
    throw InputError(path + ": not a tomsweep ledger (" +
                     (tables.empty() ? "empty database" : "no meta table") + ")");
  // A ledger missing one of its tables (dropped or renamed by hand) would
  // fail later on some query with a bare SQL error.
  for (const char* t : kTables)
    if (!tables.count(t)) throw InputError(path + ": not a tomsweep ledger (no " + t + " table)");
  const auto v = stored_schema(db);
  if (!v) throw InputError(path + ": not a tomsweep ledger (no schema version)");
  const int version = version_number(*v);
  if (version < 1 || version > kLedgerSchema)
    throw InputError(path + ": ledger schema version " + *v + ", this tomsweep reads " +
                     std::to_string(kLedgerSchema) + " (and migrates 1)");
  if (version == 1) exec(db, kMigrate1To2);
  if (coordinator) exec(db, kReadyIndex);
}

nlohmann::json campaign_record(const nlohmann::json& spec, const std::string& spec_hash) {
  return {{"type", "campaign"},
          {"name", spec.value("name", std::string())},
          {"spec_hash", spec_hash},
          {"spec", spec}};
}

nlohmann::json result_record(const std::string& job, int attempt, const std::string& worker,
                             const nlohmann::json& payload, double committed) {
  return {{"type", "result"}, {"job", job},         {"attempt", attempt},
          {"worker", worker}, {"payload", payload}, {"committed", committed}};
}

}  // namespace tom::coord::internal
