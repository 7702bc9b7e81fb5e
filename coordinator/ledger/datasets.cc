// Datasets, stored as chunks: storing a chunk (and verifying the whole once
// the last arrives), and reading them back.
#include <sqlite3.h>

#include <algorithm>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "coordinator/ledger/ledger.h"
#include "coordinator/ledger/ledger_internal.h"

namespace tom::coord {

using namespace internal;

namespace internal {

std::vector<uint8_t> joined_chunks(sqlite3* db, const std::string& dataset, size_t reserve) {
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

int64_t first_chunk_size(sqlite3* db, const std::string& dataset) {
  Stmt q(db, "SELECT length(data) FROM dataset_chunks WHERE dataset = ? AND idx = 0");
  q.bind(1, dataset);
  return q.step() ? q.i64(0) : 0;
}

}  // namespace internal

namespace {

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

ChunkOutcome Ledger::store_dataset_chunk(const std::string& dataset,
                                         const std::string& content_hash, int64_t total_size,
                                         int chunk_count, int index, const uint8_t* data,
                                         size_t size) {
  std::lock_guard<std::mutex> g(mu_);
  Tx tx(db_, batch_open_);
  const std::string where = "chunk " + std::to_string(index) + "/" + std::to_string(chunk_count);
  auto reject = [&](ChunkOutcome o, const std::string& why) {
    event_locked(
        o == ChunkOutcome::kCorrupt ? EventKind::kDatasetCorrupt : EventKind::kRejectedChunk,
        dataset, "", std::string(outcome_name(o)) + ": " + where + ": " + why);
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

}  // namespace tom::coord
