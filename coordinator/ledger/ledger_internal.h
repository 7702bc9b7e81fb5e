// Declarations shared by the files of the ledger (tom_ledger) and nothing
// else: the SQLite plumbing (sql.cc), the schema (schema.cc), the record
// shapes of the results log, and small helpers of open and integrity. Not
// installed, not included outside coordinator/ledger/. Every function that
// takes a sqlite3* runs on a connection its caller holds the Ledger's mutex
// for.
#pragma once

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "coordinator/ledger/ledger.h"

struct sqlite3;
struct sqlite3_stmt;

namespace tom::coord::internal {

// ---- sql.cc -------------------------------------------------------------

// SQLite failure with its result code, so open() can tell "not a database"
// (bad input) from an I/O error (runtime failure).
class SqlError : public LedgerError {
 public:
  SqlError(int code, const std::string& what) : LedgerError(what), code_(code) {}
  int code() const { return code_; }
  // True for SQLITE_CORRUPT and SQLITE_NOTADB: the file is not (or no longer) a database.
  bool is_damage() const;

 private:
  int code_;
};

// Throws SqlError "ledger: WHAT: SQLite's message" unless `rc` is OK, ROW or DONE.
void check(sqlite3* db, int rc, const char* what);
// Runs `sql` (one or more statements, no rows); throws SqlError.
void exec(sqlite3* db, const char* sql);
// Finalises every cached statement of `db`; call before sqlite3_close.
void forget_statements(sqlite3* db);

// One prepared statement, from the process-wide statement cache or prepared
// now; back to the cache on destruction. Throws SqlError.
class Stmt {
 public:
  Stmt(sqlite3* db, const char* sql);
  ~Stmt();
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;

  Stmt& bind(int i, const std::string& v);
  Stmt& bind(int i, const char* v) { return bind(i, std::string(v)); }
  Stmt& bind(int i, int64_t v);
  Stmt& bind(int i, int v) { return bind(i, static_cast<int64_t>(v)); }
  Stmt& bind(int i, double v);
  Stmt& bind_blob(int i, const uint8_t* data, size_t size);
  // Returns true if a row is available.
  bool step();
  void run() {
    while (step()) {
    }
  }
  std::string text(int c) const;
  int64_t i64(int c) const;
  int i32(int c) const { return static_cast<int>(i64(c)); }
  double dbl(int c) const;
  std::vector<uint8_t> blob(int c) const;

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
  // and nothing may be written outside it (throws LedgerError).
  explicit Tx(sqlite3* db, bool in_batch = false);
  ~Tx();
  Tx(const Tx&) = delete;
  Tx& operator=(const Tx&) = delete;
  void commit();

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
  explicit RelaxedSync(sqlite3* db);
  ~RelaxedSync();
  RelaxedSync(const RelaxedSync&) = delete;
  RelaxedSync& operator=(const RelaxedSync&) = delete;

 private:
  sqlite3* db_;
};

// Rows changed by the last statement on `db`.
int changes(sqlite3* db);
// SQLITE_LIMIT-safe LIMIT value for a size_t.
int64_t sql_limit(size_t n);

// A JSON column of the ledger: text that is not JSON (a damaged row) is bad
// input naming the row (InputError), not an unexplained parse failure.
nlohmann::json stored_json(const std::string& text, const std::string& what);

// ---- schema.cc ----------------------------------------------------------

// What is wrong with something checked; a check returns std::nullopt when
// nothing is.
struct Problem {
  std::string what;
};

// The schema version in the meta table as stored (text); nothing if the
// row is missing.
std::optional<std::string> stored_schema(sqlite3* db);
// A problem unless the meta table says kLedgerSchema.
std::optional<Problem> schema_problem(sqlite3* db);
// Readies the ledger's schema inside the caller's transaction. An empty
// database gets kLedgerSchema's tables if `coordinator` (opened with a
// spec); otherwise the tables and version are checked, an older version is
// migrated to kLedgerSchema (both opens do: a ledger is read and written by
// this version's queries only), and a coordinator also gets the indexes
// newer than the file. Throws InputError "PATH: not a tomsweep ledger
// (...)", or "PATH: ledger schema version V, this tomsweep reads N" for a
// version it cannot read.
void prepare_schema(sqlite3* db, const std::string& path, bool coordinator);

// ---- records of the results log (results_log.h has the line format) ----

nlohmann::json campaign_record(const nlohmann::json& spec, const std::string& spec_hash);
nlohmann::json result_record(const std::string& job, int attempt, const std::string& worker,
                             const nlohmann::json& payload, double committed);

// ---- open.cc ------------------------------------------------------------

// "; its results log ... run `tomsweep recover --db PATH`".
std::string recover_hint(const std::string& path);
// True if the ledger at `path` has a results log beside it.
bool has_log(const std::string& path);
// The inode of `path` (and its size, if asked); 0 if it cannot be stat'ed.
uint64_t inode_of(const std::string& path, int64_t* size = nullptr);

// ---- datasets.cc --------------------------------------------------------

// The chunks of `dataset` joined in order (whatever is stored).
std::vector<uint8_t> joined_chunks(sqlite3* db, const std::string& dataset, size_t reserve = 0);
// Size of chunk 0 of `dataset`, the chunk size of the dataset; 0 if absent.
int64_t first_chunk_size(sqlite3* db, const std::string& dataset);

}  // namespace tom::coord::internal
