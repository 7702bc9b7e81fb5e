// Opening a ledger: the SQLite connection, the schema, and the campaign's
// spec identity (a ledger belongs to one spec hash).
#include <sqlite3.h>
#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <set>
#include <string>
#include <utility>

#include "coordinator/ledger/ledger.h"
#include "coordinator/ledger/ledger_internal.h"
#include "sim/base/error.h"
#include "sim/base/files.h"

namespace tom::coord {

using nlohmann::json;
using namespace internal;

namespace internal {

std::string recover_hint(const std::string& path) {
  return "; its results log " + results_log_path(path) +
         " has every committed result: run "
         "`tomsweep recover --db " +
         path + "`";
}

bool has_log(const std::string& path) {
  std::error_code ec;
  return std::filesystem::exists(results_log_path(path), ec);
}

uint64_t inode_of(const std::string& path, int64_t* size) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return 0;
  if (size) *size = st.st_size;
  return static_cast<uint64_t>(st.st_ino);
}

}  // namespace internal

namespace {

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
  if (!e.is_damage()) throw e;
  throw InputError(path + ": ledger damaged (" + e.what() +
                   "), and it has no results log beside it to recover from");
}

// "PATH: ledger holds campaign 'NAME' with a different spec; changed: ...".
InputError spec_changed(const std::string& path, const std::string& name, const json& stored,
                        const json& given) {
  const auto changes = diff_specs(stored, given);
  std::string list;
  const size_t shown = std::min<size_t>(changes.size(), 8);
  for (size_t i = 0; i < shown; ++i) list += (i ? "; " : "") + changes[i];
  if (changes.size() > shown) list += "; and " + std::to_string(changes.size() - shown) + " more";
  return InputError(path + ": ledger holds campaign '" + name +
                    "' with a different spec; changed: " + (list.empty() ? "(formatting)" : list));
}

}  // namespace

// A new ledger is made whole beside its path and then linked in, so that a
// reader (status, the dashboard, a test) never opens one that is still
// empty or holds no campaign yet. If another process made the ledger
// meanwhile, ours is dropped and theirs opened (the spec check then
// applies). True if this call made the ledger.
bool Ledger::create_whole(const std::string& path, const json& spec, const Clock& clock) {
  const std::filesystem::path p(path);
  // A killed creator's leftovers ("ledger.sqlite.tmp<pid>-<n>" and its -wal, -shm).
  remove_stale_temporaries(p.has_parent_path() ? p.parent_path().string() : ".", false,
                           p.filename().string() + ".tmp");
  std::string tmp;
  auto in_our_name = [&](std::string what) {
    for (size_t at; !tmp.empty() && (at = what.find(tmp)) != std::string::npos;)
      what.replace(at, tmp.size(), path);
    return what;
  };
  try {
    return create_file_atomically_via(path, [&](const std::string& t) {
      tmp = t;
      Ledger fresh(t, clock);
      fresh.open_db(true);
      fresh.load_or_store_spec(&spec);
      // Closing the only connection checkpoints the WAL and removes it, so
      // the file alone holds the ledger when it is linked in.
      exec(fresh.db_, "PRAGMA wal_checkpoint(TRUNCATE)");
    });
  } catch (const IoError& e) {
    throw IoError(in_our_name(e.what()));
  } catch (const InputError& e) {
    throw InputError(in_our_name(e.what()));
  } catch (const SqlError& e) {
    throw LedgerError(in_our_name(e.what()));
  }
}

Ledger::Ledger(std::string path, Clock clock) : path_(std::move(path)), clock_(std::move(clock)) {}

Ledger::~Ledger() {
  if (db_) {
    forget_statements(db_);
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
        throw LedgerError(path_ + ": ledger: cannot switch to WAL mode");
    }
    exec(db_, "PRAGMA synchronous = FULL");
  } catch (const SqlError& e) {
    if (e.is_damage()) throw InputError(path_ + ": not a tomsweep ledger (" + e.what() + ")");
    throw;
  }
}

void Ledger::load_or_store_spec(const json* spec) {
  Tx tx(db_, batch_open_);
  prepare_schema(db_, path_, spec != nullptr);
  Stmt q(db_, "SELECT name, spec, hash, created FROM campaign WHERE id = 1");
  if (q.step()) {
    json stored = stored_json(q.text(1), "campaign spec");
    if (spec && json_hash(*spec) != q.text(2)) throw spec_changed(path_, q.text(0), stored, *spec);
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

std::unique_ptr<Ledger> Ledger::open(const std::string& path, const json& spec, Clock clock) {
  if (!spec.is_object()) throw InputError(path + ": ledger spec must be a JSON object");
  if (const auto why = path_lookup_problem(path))
    throw InputError(path + ": cannot open the ledger: " + *why);
  std::error_code ec;
  if (!std::filesystem::exists(path, ec) && has_log(path)) {
    const LogContents log = read_results_log(results_log_path(path));
    if (!log.results.empty() || !log.datasets.empty())
      throw LedgerDamaged(path + ": ledger missing, but " + std::to_string(log.results.size()) +
                          " result(s) were committed to it" + recover_hint(path));
  }
  const bool made = !std::filesystem::exists(path, ec) && create_whole(path, spec, clock);
  std::unique_ptr<Ledger> l(new Ledger(path, std::move(clock)));
  try {
    l->open_db(true);
    l->load_or_store_spec(&spec);
    if (made) l->created_ = true;
  } catch (const InputError& e) {
    if (!has_log(path) || std::string(e.what()).find("different spec") != std::string::npos) throw;
    rethrow_as_damage(path, e);
  } catch (const SqlError& e) {
    if (!has_log(path)) throw_unrecoverable(path, e);
    rethrow_as_damage(path, e);
  }
  if (l->created_) {
    l->append_log_locked(campaign_record(spec, l->spec_hash_));
    l->results_seen_ = 0;
  }
  l->note_files_locked();
  return l;
}

std::unique_ptr<Ledger> Ledger::open_existing(const std::string& path, Clock clock) {
  // A symlink loop is not "no such ledger file" (which exists() would say).
  if (const auto why = path_lookup_problem(path))
    throw InputError(path + ": cannot open the ledger: " + *why);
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

void Ledger::note_files_locked() {
  db_ino_ = inode_of(path_, &db_size_);
}

}  // namespace tom::coord
