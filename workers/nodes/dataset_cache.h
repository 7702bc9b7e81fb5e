// Datasets on a worker's disk, keyed by dataset id (= planner job id) and
// content hash, plus the assembly of datasets arriving in chunks over DDS.
// A dataset is used only through verified(): its bytes must hash to the
// content hash the coordinator committed for it (docs/security.md,
// "Content-addressed inputs"); any other copy of the id is deleted.
// Thread-safe: every method locks one mutex (files are read outside it).
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace tom::workers {

// Chunk size for datasets on the Dataset topic (see docs/dds.md for limits).
constexpr size_t kDatasetChunkBytes = 1 << 20;

// Hex content hash of a dataset file's bytes (FNV-1a 64, as the ledger uses).
std::string content_hash(const std::vector<uint8_t>& bytes);

class DatasetCache {
 public:
  // A cached copy of a dataset that is not what the coordinator committed:
  // its file (already deleted), the hash its name claimed, and who sent it
  // (the senders its assembly recorded; "" if unknown, e.g. a file of an
  // older build).
  struct Discarded {
    std::string path;
    std::string hash;
    std::string from;
  };

  // `dir` is created if missing; files are `<dir>/<id>-<hash>.tsds`, each
  // with `<id>-<hash>.from` (who sent its chunks) when it came over DDS.
  // Files are not read here: every use verifies them.
  explicit DatasetCache(std::string dir);

  // Path of the cached file of `id` whose name says `hash` (not verified:
  // for republishing this worker's own planner output).
  std::optional<std::string> path(const std::string& id, const std::string& hash) const;
  // Stores a whole dataset (tom::write_file_atomically) and, if
  // `from` is not empty, who sent it. Returns its path.
  std::string put(const std::string& id, const std::vector<uint8_t>& bytes,
                  const std::string& from = "");
  // Adds one chunk sent by `from`; when the last chunk of (`id`, `hash`)
  // arrives and the joined bytes have `hash`, the dataset is written to disk
  // and waiters are woken. Returns true if this call completed the dataset.
  // Chunks of a copy already on disk under that hash are ignored; copies of
  // one id with different hashes are assembled apart.
  bool add_chunk(const std::string& id, const std::string& hash, uint64_t total_bytes,
                 uint32_t total_chunks, uint32_t index, const std::vector<uint8_t>& chunk,
                 const std::string& from);
  // The bytes of `id` if a cached copy of it hashes to `hash` (read and
  // hashed now, on every call). Every other copy of `id` (another hash, or a
  // file whose bytes no longer match its name) is deleted and appended to
  // `discarded`.
  std::optional<std::vector<uint8_t>> verified(const std::string& id, const std::string& hash,
                                               std::vector<Discarded>& discarded);
  // Blocks until verified(id, hash) gives the bytes, `timeout_s` passes or
  // `cancel` returns true (checked twice a second); calls `on_discard` for
  // every copy discarded and `on_missing` every `missing_s` seconds while no
  // verified copy is there. Returns the bytes, or nothing.
  template <class Cancel, class OnDiscard, class OnMissing>
  std::optional<std::vector<uint8_t>> wait(const std::string& id, const std::string& hash,
                                           double timeout_s, Cancel cancel, OnDiscard on_discard,
                                           double missing_s, OnMissing on_missing);

  const std::string& dir() const { return dir_; }

 private:
  struct Partial {
    uint64_t total = 0;
    std::vector<std::vector<uint8_t>> chunks;
    std::vector<bool> have;
    uint32_t count = 0;
    std::set<std::string> from;
  };
  std::string dir_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  uint64_t generation_ = 0;                                         // +1 whenever a copy is stored
  std::map<std::pair<std::string, std::string>, Partial> partial_;  // (id, hash)
  std::map<std::string, std::map<std::string, std::string>> done_;  // id -> hash -> path
};

template <class Cancel, class OnDiscard, class OnMissing>
std::optional<std::vector<uint8_t>> DatasetCache::wait(const std::string& id,
                                                       const std::string& hash, double timeout_s,
                                                       Cancel cancel, OnDiscard on_discard,
                                                       double missing_s, OnMissing on_missing) {
  using Clock = std::chrono::steady_clock;
  const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
  const auto every = std::chrono::duration<double>(missing_s);
  auto next_missing = Clock::now() + every;
  for (;;) {
    uint64_t seen = 0;
    {
      std::lock_guard<std::mutex> lock(mu_);
      seen = generation_;
    }
    std::vector<Discarded> discarded;
    auto bytes = verified(id, hash, discarded);
    for (const Discarded& d : discarded) on_discard(d);
    if (bytes) return bytes;
    if (cancel() || Clock::now() >= deadline) return std::nullopt;
    if (Clock::now() >= next_missing) {
      on_missing();
      next_missing = Clock::now() + every;
    }
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait_for(lock, std::chrono::milliseconds(500), [&] { return generation_ != seen; });
  }
}

}  // namespace tom::workers
