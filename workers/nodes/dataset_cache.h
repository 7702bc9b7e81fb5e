// Datasets on a worker's disk, keyed by dataset id (= planner job id) and
// verified by content hash, plus the assembly of datasets arriving in chunks
// over DDS. Thread-safe: every method locks one mutex.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

namespace tom::workers {

// Chunk size for datasets on the Dataset topic (see docs/dds.md for limits).
constexpr size_t kDatasetChunkBytes = 1 << 20;

// Hex content hash of a dataset file's bytes (FNV-1a 64, as the ledger uses).
std::string content_hash(const std::vector<uint8_t>& bytes);

class DatasetCache {
 public:
  // `dir` is created if missing; files are `<dir>/<id>-<hash>.tsds`.
  explicit DatasetCache(std::string dir);

  // Path of the cached file for `id`, if one is complete on disk.
  std::optional<std::string> path(const std::string& id) const;
  // Stores a whole dataset (atomically: temporary file + rename). Returns its path.
  std::string put(const std::string& id, const std::vector<uint8_t>& bytes);
  // Adds one chunk; when the last chunk of `id` arrives and the joined bytes
  // have `hash`, the dataset is written to disk and waiters are woken.
  // Returns true if this call completed the dataset. Chunks of a dataset
  // already on disk are ignored; inconsistent metadata restarts the assembly.
  bool add_chunk(const std::string& id, const std::string& hash, uint64_t total_bytes,
                 uint32_t total_chunks, uint32_t index, const std::vector<uint8_t>& chunk);
  // Blocks until `id` is on disk or `timeout_s` passes (or `cancel` returns
  // true, checked twice a second). Returns the path, or nothing.
  template <class Cancel>
  std::optional<std::string> wait(const std::string& id, double timeout_s, Cancel cancel);

  const std::string& dir() const { return dir_; }

 private:
  struct Partial {
    std::string hash;
    uint64_t total = 0;
    std::vector<std::vector<uint8_t>> chunks;
    std::vector<bool> have;
    uint32_t count = 0;
  };
  std::optional<std::string> path_locked(const std::string& id) const;
  std::string dir_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::map<std::string, Partial> partial_;
  std::map<std::string, std::string> done_;  // id -> path
};

template <class Cancel>
std::optional<std::string> DatasetCache::wait(const std::string& id, double timeout_s,
                                              Cancel cancel) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  std::unique_lock<std::mutex> lock(mu_);
  for (;;) {
    if (auto p = path_locked(id)) return p;
    if (cancel() || std::chrono::steady_clock::now() >= deadline) return std::nullopt;
    cv_.wait_for(lock, std::chrono::milliseconds(500));
  }
}

}  // namespace tom::workers
