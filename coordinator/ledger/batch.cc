// Group commit (LedgerBatch) and the results log's side of every write: the
// records a commit appends, held back while a batch is open.
#include <sqlite3.h>

#include <filesystem>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "coordinator/ledger/ledger.h"
#include "coordinator/ledger/ledger_internal.h"
#include "sim/base/error.h"
#include "sim/base/files.h"

namespace tom::coord {

using nlohmann::json;
using namespace internal;

void Ledger::append_log_locked(const json& rec) {
  if (batch_open_) {
    batch_log_.push_back(rec);  // appended once the batch is committed
    return;
  }
  if (!log_) log_ = std::make_unique<ResultsLog>(results_log_path(path_));
  log_->append(rec);
}

void Ledger::log_dataset_locked(const std::string& id, const std::string& hash, int64_t size,
                                int chunk_count, int64_t chunk_size,
                                const std::vector<uint8_t>& bytes) {
  const std::string dir = dataset_copies_dir(path_);
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw IoError(dir + ": cannot create the dataset copies folder: " + ec.message());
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
    throw LedgerError(path_ +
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

}  // namespace tom::coord
