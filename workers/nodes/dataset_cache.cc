#include "workers/nodes/dataset_cache.h"

#include "sim/base/files.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "sim/dataset.h"

namespace tom::workers {

namespace fs = std::filesystem;

namespace {

// "<file>.from" beside "<file>.tsds".
std::string from_path(const std::string& tsds) {
  return tsds.substr(0, tsds.size() - std::string(".tsds").size()) + ".from";
}

std::optional<std::vector<uint8_t>> read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                             std::istreambuf_iterator<char>());
  if (in.bad()) return std::nullopt;
  return bytes;
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::string s((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r')) s.pop_back();
  return s;
}

}  // namespace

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
    const std::string stem = e.path().stem().string();
    done_[name.substr(0, dash)][stem.substr(dash + 1)] = e.path().string();
  }
}

std::optional<std::string> DatasetCache::path(const std::string& id,
                                              const std::string& hash) const {
  std::lock_guard<std::mutex> lock(mu_);
  const auto it = done_.find(id);
  if (it == done_.end()) return std::nullopt;
  const auto h = it->second.find(hash);
  if (h == it->second.end()) return std::nullopt;
  return h->second;
}

std::string DatasetCache::put(const std::string& id, const std::vector<uint8_t>& bytes,
                              const std::string& from) {
  const std::string hash = content_hash(bytes);
  const std::string path = dir_ + "/" + id + "-" + hash + ".tsds";
  if (!from.empty()) {
    write_file_atomically(from_path(path), from + "\n");
  }
  write_file_atomically(path, bytes);  // names the path on failure
  {
    std::lock_guard<std::mutex> lock(mu_);
    done_[id][hash] = path;
    partial_.erase({id, hash});
    ++generation_;
  }
  cv_.notify_all();
  return path;
}

bool DatasetCache::add_chunk(const std::string& id, const std::string& hash, uint64_t total_bytes,
                             uint32_t total_chunks, uint32_t index,
                             const std::vector<uint8_t>& chunk, const std::string& from) {
  std::vector<uint8_t> whole;
  std::string senders;
  {
    std::lock_guard<std::mutex> lock(mu_);
    const auto d = done_.find(id);
    if (d != done_.end() && d->second.count(hash)) return false;
    if (total_chunks == 0 || index >= total_chunks) return false;
    Partial& p = partial_[{id, hash}];
    if (p.total != total_bytes || p.chunks.size() != total_chunks) {
      p = Partial{};
      p.total = total_bytes;
      p.chunks.assign(total_chunks, {});
      p.have.assign(total_chunks, false);
    }
    if (p.have[index]) return false;
    p.have[index] = true;
    p.chunks[index] = chunk;
    p.from.insert(from);
    if (++p.count < total_chunks) return false;
    for (auto& c : p.chunks) whole.insert(whole.end(), c.begin(), c.end());
    for (const std::string& f : p.from) senders += (senders.empty() ? "" : "; ") + f;
    const bool ok = whole.size() == total_bytes && content_hash(whole) == hash;
    partial_.erase({id, hash});
    if (!ok) return false;  // a corrupt copy: wait for the chunks to be served again
  }
  put(id, whole, senders);
  return true;
}

std::optional<std::vector<uint8_t>> DatasetCache::verified(const std::string& id,
                                                           const std::string& hash,
                                                           std::vector<Discarded>& discarded) {
  std::map<std::string, std::string> copies;  // hash -> path
  {
    std::lock_guard<std::mutex> lock(mu_);
    const auto it = done_.find(id);
    if (it == done_.end()) return std::nullopt;
    copies = it->second;
  }
  std::optional<std::vector<uint8_t>> good;
  for (const auto& [claimed, path] : copies) {
    if (claimed == hash && !good) {
      auto bytes = read_bytes(path);
      if (bytes && content_hash(*bytes) == hash) {
        good = std::move(bytes);
        continue;
      }
    }
    discarded.push_back({path, claimed, read_text(from_path(path))});
    std::error_code ec;
    fs::remove(path, ec);
    fs::remove(from_path(path), ec);
    std::lock_guard<std::mutex> lock(mu_);
    auto it = done_.find(id);
    if (it != done_.end() && it->second.count(claimed) && it->second[claimed] == path) {
      it->second.erase(claimed);
      if (it->second.empty()) done_.erase(it);
    }
  }
  return good;
}

}  // namespace tom::workers
