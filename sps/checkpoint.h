// Checkpoints of a training run (save, verify, restore) and the byte
// helpers the model file shares with them. Private to tom_sps: it includes
// LibTorch, so only trainer.cc and checkpoint.cc include it.
#pragma once

#include <string>
#include <vector>

#include <torch/torch.h>
#include <nlohmann/json.hpp>

#include "sim/base/rng.h"
#include "sps/net.h"

namespace tom::sps {

// Everything that changes from epoch to epoch, besides the model and optimiser.
struct RunState {
  int epoch = 0;  // epochs finished
  int best_epoch = 0;
  double best_acc = -1.0;
  bool finished = false;
  nlohmann::json history = nlohmann::json::array();
};

// The bytes of `ar`, serialised in memory (never through LibTorch's own file
// writer; see checkpoint.cc).
std::string archive_bytes(torch::serialize::OutputArchive& ar);

// FNV-1a 64 of `bytes`, as hex.
std::string bytes_checksum(const std::string& bytes);

// Writes the checkpoint of a run at `path` atomically, its checksum beside it
// (PATH.sum). Throws IoError if it cannot be written.
void save_checkpoint(const std::string& path, const nlohmann::json& settings_json,
                     const std::string& fp, const RunState& st, const sim::Rng& rng, SpsNet& net,
                     const torch::optim::Adam& opt, const std::vector<torch::Tensor>& best);

// Restores a checkpoint; false if there is none (or it does not match its
// checksum: it is removed and training starts over). Throws InputError if it
// belongs to other settings or data. Sets LibTorch's global CPU generator.
bool load_checkpoint(const std::string& path, const nlohmann::json& settings_json,
                     const std::string& fp, RunState& st, sim::Rng& rng, SpsNet& net,
                     torch::optim::Adam& opt, std::vector<torch::Tensor>& best);

}  // namespace tom::sps
