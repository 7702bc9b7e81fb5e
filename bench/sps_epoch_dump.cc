// Writes what `tomsweep train` feeds its network, for the PyTorch loop in
// bench/sps_reference.py ("train" mode): the validation set (val.bin) and, for
// each of the first E epochs, every training sample in that epoch's order with
// its fresh distractors and symmetry (epochNNN.bin), in the raw format of
// sps_step_bench. Default training settings (the paper's), seed 1.
//
//   sps_epoch_dump --data train25.tsds --epochs 3 --out DIR [--arch bel|nobel]
//
// Exit 2 on bad arguments or data, 1 if DIR cannot be written.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "sim/base/error.h"
#include "sim/base/rng.h"
#include "sim/dataset.h"
#include "sps/api.h"
#include "sps/encoding.h"
#include "sps/pipeline.h"

namespace tom::sps {
namespace {

bool write_batch(const Batch& b, const std::string& path) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  const int64_t dims[4] = {b.x.size(0), b.x.size(1), b.x.size(2), b.x.size(3)};
  f.write(reinterpret_cast<const char*>(dims), sizeof dims);
  for (const torch::Tensor& t : {b.x, b.target, b.action, b.position, b.belief, b.belief_mask}) {
    const torch::Tensor c = t.contiguous();
    f.write(static_cast<const char*>(c.data_ptr()),
            static_cast<std::streamsize>(c.numel() * static_cast<int64_t>(c.element_size())));
  }
  return static_cast<bool>(f);
}

int run(int argc, char** argv) {
  std::string data, out, arch = "bel";
  int epochs = 3;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i], v = argv[i + 1];
    if (a == "--data")
      data = v;
    else if (a == "--out")
      out = v;
    else if (a == "--arch")
      arch = v;
    else if (a == "--epochs")
      epochs = std::atoi(v.c_str());
    else {
      std::fprintf(stderr, "sps_epoch_dump: unknown option %s\n", a.c_str());
      return 2;
    }
  }
  if (data.empty() || out.empty() || epochs < 1 || (arch != "bel" && arch != "nobel")) {
    std::fprintf(stderr,
                 "usage: sps_epoch_dump --data FILE --epochs N --out DIR [--arch bel|nobel]\n");
    return 2;
  }
  const sim::Dataset d = sim::read_dataset(data);
  const Corpus corpus = make_corpus({&d}, "dump");
  TrainSettings s;
  s.arch = arch == "bel" ? Arch::kBel : Arch::kNobel;
  const TrainData td = prepare_training(s, corpus);
  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  if (!write_batch(td.val, out + "/val.bin")) {
    std::fprintf(stderr, "sps_epoch_dump: cannot write %s\n", out.c_str());
    return 1;
  }
  const int64_t n = static_cast<int64_t>(td.train_refs.size());
  sim::Rng shuffle_rng(sim::derive_seed(s.seed, 2));  // train()'s shuffle stream
  std::vector<int64_t> order;
  std::vector<float> scratch(static_cast<size_t>(planes_for(s.window) * corpus.cells));
  Batch all = make_batch(n, corpus, s.window);
  for (int e = 1; e <= epochs; ++e) {
    shuffle_order(shuffle_rng, n, &order);
    fill_train_batch(corpus, td, s, order, 0, n, augment_seed(s, e), &all, scratch.data());
    char name[32];
    std::snprintf(name, sizeof name, "/epoch%03d.bin", e);
    if (!write_batch(all, out + name)) {
      std::fprintf(stderr, "sps_epoch_dump: cannot write %s%s\n", out.c_str(), name);
      return 1;
    }
  }
  std::printf("sps_epoch_dump: %lld training samples x %d epochs, %lld validation -> %s\n",
              static_cast<long long>(n), epochs, static_cast<long long>(td.val.x.size(0)),
              out.c_str());
  return 0;
}

}  // namespace
}  // namespace tom::sps

int main(int argc, char** argv) {
  try {
    return tom::sps::run(argc, argv);
  } catch (const tom::InputError& e) {
    std::fprintf(stderr, "sps_epoch_dump: %s\n", e.what());
    return 2;
  }
}
