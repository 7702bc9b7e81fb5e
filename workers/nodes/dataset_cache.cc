#include "workers/nodes/dataset_cache.h"

#include "coordinator/ledger/results_log.h"

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "sim/dataset.h"

namespace tom::workers {

namespace fs = std::filesystem;

std::string content_hash(const std::vector<uint8_t>& bytes) {
  return sim::hex64(sim::fnv1a64(bytes.data(), bytes.size()));
}

DatasetCache::DatasetCache(std::string dir) : dir_(std::move(dir)) {
  fs::create_directories(dir_);
  // Files of earlier runs: "<id>-<hash>.tsds" (a ".tmp" is an interrupted write).
  for (const auto& e : fs::directory_iterator(dir_)) {
    const std::string name = e.path().filename().string();
    if (e.path().extension() != ".tsds") continue;
    const auto dash = name.find('-');
    if (dash == std::string::npos) continue;
    done_[name.substr(0, dash)] = e.path().string();
  }
}

std::optional<std::string> DatasetCache::path_locked(const std::string& id) const {
  auto it = done_.find(id);
  if (it == done_.end()) return std::nullopt;
  return it->second;
}

std::optional<std::string> DatasetCache::path(const std::string& id) const {
  std::lock_guard<std::mutex> lock(mu_);
  return path_locked(id);
}

std::string DatasetCache::put(const std::string& id, const std::vector<uint8_t>& bytes) {
  const std::string path = dir_ + "/" + id + "-" + content_hash(bytes) + ".tsds";
  coord::write_file_atomically(path, bytes.data(), bytes.size());  // names the path on failure
  {
    std::lock_guard<std::mutex> lock(mu_);
    done_[id] = path;
    partial_.erase(id);
  }
  cv_.notify_all();
  return path;
}

bool DatasetCache::add_chunk(const std::string& id, const std::string& hash, uint64_t total_bytes,
                             uint32_t total_chunks, uint32_t index,
                             const std::vector<uint8_t>& chunk) {
  std::vector<uint8_t> whole;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (done_.count(id) || total_chunks == 0 || index >= total_chunks) return false;
    Partial& p = partial_[id];
    if (p.hash != hash || p.total != total_bytes || p.chunks.size() != total_chunks) {
      p = Partial{};
      p.hash = hash;
      p.total = total_bytes;
      p.chunks.assign(total_chunks, {});
      p.have.assign(total_chunks, false);
    }
    if (p.have[index]) return false;
    p.have[index] = true;
    p.chunks[index] = chunk;
    if (++p.count < total_chunks) return false;
    for (auto& c : p.chunks) whole.insert(whole.end(), c.begin(), c.end());
    const bool ok = whole.size() == total_bytes && content_hash(whole) == hash;
    partial_.erase(id);
    if (!ok) return false;  // a corrupt copy: wait for the chunks to be served again
  }
  put(id, whole);
  return true;
}

}  // namespace tom::workers
