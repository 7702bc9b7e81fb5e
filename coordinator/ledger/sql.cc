// The SQLite plumbing of the ledger: errors, the statement cache, Stmt, Tx
// and RelaxedSync (ledger_internal.h).
#include <sqlite3.h>

#include <cstdint>
#include <mutex>
#include <stdexcept>
#include <string>
#include <unordered_map>

#include "coordinator/ledger/ledger_internal.h"
#include "sim/base/error.h"

namespace tom::coord::internal {

using nlohmann::json;

namespace {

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

}  // namespace

bool SqlError::is_damage() const {
  return code_ == SQLITE_CORRUPT || code_ == SQLITE_NOTADB;
}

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

void forget_statements(sqlite3* db) {
  StatementCache::instance().forget(db);
}

Stmt::Stmt(sqlite3* db, const char* sql) : db_(db), s_(StatementCache::instance().take(db, sql)) {
  if (s_ == nullptr) check(db, sqlite3_prepare_v2(db, sql, -1, &s_, nullptr), sql);
}

Stmt::~Stmt() {
  if (s_ != nullptr) StatementCache::instance().give_back(db_, s_);
}

Stmt& Stmt::bind(int i, const std::string& v) {
  check(db_, sqlite3_bind_text(s_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT),
        "bind");
  return *this;
}

Stmt& Stmt::bind(int i, int64_t v) {
  check(db_, sqlite3_bind_int64(s_, i, v), "bind");
  return *this;
}

Stmt& Stmt::bind(int i, double v) {
  check(db_, sqlite3_bind_double(s_, i, v), "bind");
  return *this;
}

Stmt& Stmt::bind_blob(int i, const uint8_t* data, size_t size) {
  check(db_,
        sqlite3_bind_blob64(s_, i, size ? data : reinterpret_cast<const uint8_t*>(""), size,
                            SQLITE_TRANSIENT),
        "bind");
  return *this;
}

bool Stmt::step() {
  const int rc = sqlite3_step(s_);
  check(db_, rc, sqlite3_sql(s_));
  return rc == SQLITE_ROW;
}

std::string Stmt::text(int c) const {
  const auto* p = sqlite3_column_text(s_, c);
  return p ? std::string(reinterpret_cast<const char*>(p),
                         static_cast<size_t>(sqlite3_column_bytes(s_, c)))
           : std::string();
}

int64_t Stmt::i64(int c) const {
  return sqlite3_column_int64(s_, c);
}

double Stmt::dbl(int c) const {
  return sqlite3_column_double(s_, c);
}

std::vector<uint8_t> Stmt::blob(int c) const {
  const auto* p = static_cast<const uint8_t*>(sqlite3_column_blob(s_, c));
  const int n = sqlite3_column_bytes(s_, c);
  return p ? std::vector<uint8_t>(p, p + n) : std::vector<uint8_t>();
}

Tx::Tx(sqlite3* db, bool in_batch) : db_(db), nested_(sqlite3_get_autocommit(db) == 0) {
  if (in_batch && !nested_)
    throw LedgerError("ledger: the open batch was rolled back by an earlier error");
  exec(db, nested_ ? "SAVEPOINT tom_call" : "BEGIN IMMEDIATE");
}

Tx::~Tx() {
  if (done_) return;
  sqlite3_exec(db_, nested_ ? "ROLLBACK TO tom_call; RELEASE tom_call" : "ROLLBACK", nullptr,
               nullptr, nullptr);
}

void Tx::commit() {
  exec(db_, nested_ ? "RELEASE tom_call" : "COMMIT");
  done_ = true;
}

RelaxedSync::RelaxedSync(sqlite3* db) : db_(sqlite3_get_autocommit(db) ? db : nullptr) {
  if (db_) exec(db_, "PRAGMA synchronous = NORMAL");
}

RelaxedSync::~RelaxedSync() {
  if (db_) sqlite3_exec(db_, "PRAGMA synchronous = FULL", nullptr, nullptr, nullptr);
}

int changes(sqlite3* db) {
  return sqlite3_changes(db);
}

int64_t sql_limit(size_t n) {
  return n > static_cast<size_t>(INT64_MAX) ? INT64_MAX : static_cast<int64_t>(n);
}

json stored_json(const std::string& text, const std::string& what) {
  try {
    return json::parse(text);
  } catch (const json::exception& e) {
    throw InputError("ledger: " + what + " is not valid JSON (" + e.what() + ")");
  }
}

}  // namespace tom::coord::internal
