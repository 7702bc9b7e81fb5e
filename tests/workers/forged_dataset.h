// A forged tomsweep/Dataset for a campaign's real dataset ids, and an honest
// run to compare with (issue 28): the 3-job campaign, a planner job's
// dataset made with another map seed (valid, same shape, so a trainer would
// train on it), its chunks as a worker writes them, and the committed
// results without what differs between two honest runs. For
// poisoned_dataset_test.cc (open domain) and least_privilege_test.cc (secure).
#pragma once

#include <algorithm>
#include <cstdint>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "coordinator/campaign/jobs.h"
#include "coordinator/ledger/ledger.h"
#include "sim/dataset.h"
#include "workers/dds/dds.h"
#include "workers/nodes/dataset_cache.h"
#include "workers/protocol/protocol.h"

namespace tom::e2e {

// One trainer on one 2-map training set and a 2-map test set: three jobs.
inline constexpr const char* kPoisonCampaign = R"(name = "poison"
root_seed = 5

[grid]
maps = [2]
lr = [0.001]
seed = [1]
arch = ["bel"]
test_agents = [250]

[planner]
trajectories = 4
test_maps = 2

[training]
max_epochs = 3
min_epochs = 1
patience = 3
milestones = [2]
validation_maps = 1
)";

// Writes kPoisonCampaign to DIR/poison.toml; returns that path.
inline std::string write_poison_campaign(const std::string& dir) {
  const std::string path = dir + "/poison.toml";
  std::ofstream(path) << kPoisonCampaign;
  return path;
}

// A result payload without what differs between two honest runs: CPU times,
// training speed and the model's path (each worker has its own cache).
inline nlohmann::json comparable(nlohmann::json j) {
  if (j.is_object()) {
    j.erase("cpu_seconds");
    j.erase("samples_per_s");
    j.erase("model");
    for (auto& [k, v] : j.items()) v = comparable(v);
  } else if (j.is_array()) {
    for (auto& v : j) v = comparable(v);
  }
  return j;
}

// Every committed result of the ledger `db`, comparable, by job id.
inline std::map<std::string, nlohmann::json> results_of(const std::string& db) {
  std::map<std::string, nlohmann::json> out;
  for (const auto& r : coord::Ledger::open_existing(db)->results())
    out[r.job] = comparable(r.payload);
  return out;
}

// A planner job's dataset made with another map-set seed: a valid dataset
// of the same shape that a trainer would happily train on.
inline std::vector<uint8_t> forged_dataset(const coord::Job& planner) {
  nlohmann::json desc = planner.descriptor;
  desc["seed"] = desc["seed"].get<uint64_t>() + 99;
  return sim::encode_dataset(sim::generate_dataset(coord::dataset_settings(desc), 1));
}

// Writes `bytes` as dataset `id` of `campaign` in worker-sized chunks,
// claiming `hash` (by default their own, so the chunks are self-consistent).
// Not thread-safe (one writer).
inline void publish_dataset(dds::Writer<protocol::Dataset>& writer, const std::string& campaign,
                            const std::string& id, const std::vector<uint8_t>& bytes,
                            std::string hash = "") {
  if (hash.empty()) hash = workers::content_hash(bytes);
  const size_t step = workers::kDatasetChunkBytes;
  const auto n = static_cast<uint32_t>((bytes.size() + step - 1) / step);
  for (uint32_t i = 0; i < n; ++i) {
    protocol::Dataset c = protocol::dataset_chunk_header(campaign, id, hash, bytes.size(), n, i);
    c.chunk.assign(bytes.begin() + static_cast<long>(i * step),
                   bytes.begin() + static_cast<long>(std::min(bytes.size(), (i + 1) * step)));
    writer.write(c);
  }
}

}  // namespace tom::e2e
