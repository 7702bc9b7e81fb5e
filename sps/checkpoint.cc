// Checkpoints of a training run: save, verify against the checksum beside
// them, restore (SPEC §4).
#include "sps/checkpoint.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>

#include "sim/base/error.h"
#include "sim/base/files.h"
#include "sim/dataset.h"
#include "sps/api.h"

namespace tom::sps {

namespace fs = std::filesystem;

namespace {

constexpr const char* kCheckpointFormat = "tomsweep-sps-checkpoint-1";

// FNV-1a 64 of a file's bytes, as hex ("" if it cannot be read).
std::string file_checksum(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                   std::istreambuf_iterator<char>());
  if (!in.eof() && !in.good()) return "";
  return sim::hex64(sim::fnv1a64(bytes.data(), bytes.size()));
}

}  // namespace

// The bytes of `ar`, serialised in memory. LibTorch's own file writer must
// not see a full disk: its writer's destructor throws again after a short
// write ("unexpected pos"), which ends the process (exit 134) from a
// destructor no catch can reach.
std::string archive_bytes(torch::serialize::OutputArchive& ar) {
  std::ostringstream out(std::ios::binary);
  ar.save_to(out);
  return std::move(out).str();
}

std::string bytes_checksum(const std::string& bytes) {
  return sim::hex64(sim::fnv1a64(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()));
}

void save_checkpoint(const std::string& path, const nlohmann::json& settings_json,
                     const std::string& fp, const RunState& st, const sim::Rng& rng, SpsNet& net,
                     const torch::optim::Adam& opt, const std::vector<torch::Tensor>& best) {
  nlohmann::json meta = {
      {"format", kCheckpointFormat}, {"settings", settings_json},   {"data", fp},
      {"epoch", st.epoch},           {"best_epoch", st.best_epoch}, {"best_acc", st.best_acc},
      {"finished", st.finished},     {"history", st.history}};
  meta["shuffle_rng"] = std::vector<uint64_t>(rng.state(), rng.state() + 4);
  torch::serialize::OutputArchive ar;
  ar.write("meta", c10::IValue(meta.dump()));
  torch::serialize::OutputArchive model_ar, opt_ar, best_ar;
  net->save(model_ar);
  opt.save(opt_ar);
  for (size_t i = 0; i < best.size(); ++i) best_ar.write("t" + std::to_string(i), best[i]);
  ar.write("model", model_ar);
  ar.write("optimizer", opt_ar);
  ar.write("best", best_ar);
  ar.write("torch_rng", at::detail::getDefaultCPUGenerator().get_state());
  // Its checksum beside it, written before the checkpoint is renamed into
  // place, with the previous one's kept on a second line: whichever of the
  // two files a crash leaves current, the checkpoint matches a line.
  const std::string bytes = archive_bytes(ar);
  const std::string sum = path + ".sum";
  std::string previous;
  {
    std::ifstream in(sum);
    in >> previous;
  }
  write_file_atomically(sum, bytes_checksum(bytes) + "\n" + previous + "\n");
  write_file_atomically(path, bytes);
}

bool load_checkpoint(const std::string& path, const nlohmann::json& settings_json,
                     const std::string& fp, RunState& st, sim::Rng& rng, SpsNet& net,
                     torch::optim::Adam& opt, std::vector<torch::Tensor>& best) {
  if (!fs::exists(path)) return false;
  {
    // A damaged checkpoint (flipped bytes, a torn copy) is never resumed:
    // it costs the epochs it held, not a wrong model.
    std::ifstream in(path + ".sum");
    std::string want, previous;
    in >> want >> previous;
    const std::string got = file_checksum(path);
    if (got.empty() || (want != got && previous != got)) {
      std::fprintf(stderr,
                   "checkpoint '%s' does not match its checksum (%s, recorded %s); training "
                   "starts over\n",
                   path.c_str(), got.c_str(), want.empty() ? "none" : want.c_str());
      std::error_code ec;
      fs::remove(path, ec);
      fs::remove(path + ".sum", ec);
      return false;
    }
  }
  try {
    torch::serialize::InputArchive ar;
    ar.load_from(path);
    c10::IValue v;
    ar.read("meta", v);
    const nlohmann::json meta = nlohmann::json::parse(v.toStringRef());
    if (meta.value("format", "") != kCheckpointFormat)
      throw InputError("checkpoint '" + path + "': unknown format");
    // Compared as this build reads them, so that a checkpoint written before
    // a setting existed (it lacks the key; the default keeps the old bytes)
    // still resumes after an upgrade.
    bool same = false;
    try {
      same = normalized_settings(meta.at("settings")) == settings_json;
    } catch (const InputError&) {
      // A key this build does not know: other settings (same stays false).
    }
    if (!same) {
      throw InputError("checkpoint '" + path +
                       "' was made with other settings: " + meta.at("settings").dump());
    }
    if (meta.at("data") != fp)
      throw InputError("checkpoint '" + path + "' was made from other training data");
    st.epoch = meta.at("epoch").get<int>();
    st.best_epoch = meta.at("best_epoch").get<int>();
    st.best_acc = meta.at("best_acc").get<double>();
    st.finished = meta.at("finished").get<bool>();
    st.history = meta.at("history");
    const auto rs = meta.at("shuffle_rng").get<std::vector<uint64_t>>();
    if (rs.size() != 4) throw InputError("checkpoint '" + path + "': bad RNG state");
    rng.set_state(rs.data());
    torch::serialize::InputArchive model_ar, opt_ar, best_ar;
    ar.read("model", model_ar);
    ar.read("optimizer", opt_ar);
    ar.read("best", best_ar);
    net->load(model_ar);
    opt.load(opt_ar);
    for (size_t i = 0; i < best.size(); ++i) best_ar.read("t" + std::to_string(i), best[i]);
    torch::Tensor g;
    ar.read("torch_rng", g);
    at::Generator gen = at::detail::getDefaultCPUGenerator();  // a handle to the global generator
    std::lock_guard<std::mutex> lock(gen.mutex());
    gen.set_state(g);
  } catch (const c10::Error& e) {
    throw InputError("checkpoint '" + path +
                     "' cannot be read: " + std::string(e.what_without_backtrace()));
  } catch (const nlohmann::json::exception& e) {
    throw InputError("checkpoint '" + path + "' has a corrupt header: " + std::string(e.what()));
  }
  return true;
}

}  // namespace tom::sps
