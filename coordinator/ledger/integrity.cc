// The ledger's checks against damage: check_integrity (at a coordinator's
// start, against the results log) and check_alive (every tick).
#include <sqlite3.h>

#include <cstring>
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

// What is wrong with the ledger's structure: PRAGMA quick_check, the meta row
// and the campaign row of `spec_hash`; nothing if it is sound.
std::optional<Problem> structure_problem(sqlite3* db, const std::string& spec_hash) {
  {
    Stmt s(db, "PRAGMA quick_check");
    std::string first;
    while (s.step())
      if (first.empty()) first = s.text(0);
    if (first != "ok") return Problem{"quick_check: " + first};
  }
  if (auto p = schema_problem(db)) return p;
  Stmt s(db, "SELECT hash FROM campaign WHERE id = 1");
  if (!s.step() || s.text(0) != spec_hash) return Problem{"campaign row lost"};
  return std::nullopt;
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
    c.results.push_back(result_record(s.text(0), s.i32(1), s.text(2),
                                      stored_json(s.text(3), "result of job " + s.text(0)),
                                      s.dbl(4)));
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

// The file's header is still SQLite's (not zeroed or overwritten from the
// start). Read through SQLite's own descriptor: opening and closing the file
// here would drop this process's POSIX locks on it, and another process's
// connection could then checkpoint and delete the -wal under us (its
// commits then invisible to everyone else).
bool header_intact(sqlite3* db) {
  char magic[16] = {};
  sqlite3_file* f = nullptr;
  return !(sqlite3_file_control(db, "main", SQLITE_FCNTL_FILE_POINTER, &f) == SQLITE_OK && f &&
           f->pMethods && f->pMethods->xRead(f, magic, sizeof magic, 0) == SQLITE_OK &&
           std::memcmp(magic, "SQLite format 3", 16) != 0);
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
    if (const auto problem = structure_problem(db_, spec_hash_)) throw damaged(problem->what);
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
  if (!log.header) append_log_locked(campaign_record(spec_, spec_hash_));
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
  // Extended with zeros, or overwritten from the start.
  if (size > 0 && !header_intact(db_))
    throw damaged("its SQLite header is gone" + recover_hint(path_));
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
    if (const auto problem = schema_problem(db_))
      throw damaged(problem->what + recover_hint(path_));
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

}  // namespace tom::coord
