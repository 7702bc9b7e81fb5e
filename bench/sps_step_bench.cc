// SPS training step, interleaved: every C++ variant and the PyTorch reference
// (bench/sps_reference.py, run as a child process that steps on command) take
// turns, a fixed number of steps each, round after round, on the same fixed
// batch: the first batch a real `tomsweep train` run on --data feeds its
// network (real sparse one-hot planes, distractors, symmetry). Each turn is
// timed in the process that does the work (CPU time of that process, and wall
// time), so a loaded machine slows every variant alike within a round.
//
//   sps_step_bench --data train25.tsds [--arch bel|nobel] [--rounds 7] [--steps 20]
//                  [--warmup 30] [--reference bench/sps_reference.py | none]
//                  [--glibc-default-allocator]    C++ side without keep_freed_memory()
//                  [--reference-tuned-allocator]  reference with the same allocator settings
//
// Prints one line per round and variant, then per variant the median and the
// min-max of samples per CPU-second over the rounds and the median of the
// per-round ratio to the reference. Exit 2 on bad arguments.
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fstream>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "sim/base/error.h"
#include "sim/base/rng.h"
#include "sim/dataset.h"
#include "sps/api.h"
#include "sps/encoding.h"
#include "sps/loss.h"
#include "sps/net.h"
#include "sps/pipeline.h"

namespace tom::sps {
namespace {

double cpu_now() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double wall_now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

long minor_faults() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_minflt;
}

struct Turn {
  double cpu = 0, wall = 0;
  double faults_per_step = 0;
};

// One C++ way of doing the step, with its own network and optimiser (same
// initial weights for every variant).
struct Variant {
  std::string name;
  SpsNet net{nullptr};
  std::unique_ptr<torch::optim::Adam> opt;
  std::vector<torch::Tensor> weights;
  Batch batch;
  bool analytic_penalty = true;

  Variant(std::string n, bool beliefs, bool fused, bool analytic, Batch b)
      : name(std::move(n)), batch(std::move(b)), analytic_penalty(analytic) {
    torch::manual_seed(0);
    net = SpsNet(
        SpsOptions(batch.x.size(2), batch.x.size(3)).in_planes(batch.x.size(1)).beliefs(beliefs));
    net->fused = fused;
    net->train();
    opt = std::make_unique<torch::optim::Adam>(net->parameters(), torch::optim::AdamOptions(1e-3));
    weights = penalised_weights(net);
  }
  // The trainer's step (sps/trainer.cc) with the paper's L1/L2.
  void step() {
    const LossTerms lt = compute_loss(net->forward(batch.x), batch, weights, 0.005, 0.001,
                                      RegReduction::kSum, !analytic_penalty);
    opt->zero_grad();
    lt.total.backward();
    if (analytic_penalty) add_penalty_grad(weights, 0.005, 0.001, RegReduction::kSum);
    opt->step();
  }
  Turn run(int steps) {
    const long f0 = minor_faults();
    const double c0 = cpu_now(), w0 = wall_now();
    for (int i = 0; i < steps; ++i) step();
    Turn t{cpu_now() - c0, wall_now() - w0, 0};
    t.faults_per_step = static_cast<double>(minor_faults() - f0) / steps;
    return t;
  }
};

// The Python reference as a child: it reads "<steps>\n" and answers
// "<cpu seconds> <wall seconds> <page faults per step>\n" after that many
// steps. With `tuned_env` it runs with glibc tunables equal to what
// keep_freed_memory() sets (the same allocator behaviour as tomsweep).
class Reference {
 public:
  Reference(const std::string& python, const std::string& script, const std::string& batch_file,
            bool beliefs, int warmup, bool tuned_env) {
    int to_child[2], from_child[2];
    if (pipe(to_child) != 0 || pipe(from_child) != 0) throw std::runtime_error("pipe failed");
    pid_ = fork();
    if (pid_ < 0) throw std::runtime_error("fork failed");
    if (pid_ == 0) {
      dup2(to_child[0], 0);
      dup2(from_child[1], 1);
      close(to_child[1]);
      close(from_child[0]);
      if (tuned_env) {
        setenv("GLIBC_TUNABLES",
               "glibc.malloc.mmap_threshold=33554432:glibc.malloc.trim_threshold=1073741824", 1);
      }
      const std::string warm = std::to_string(warmup);
      std::vector<const char*> argv = {python.c_str(),     script.c_str(), "serve",
                                       batch_file.c_str(), "--warmup",     warm.c_str()};
      if (!beliefs) argv.push_back("--nobel");
      argv.push_back(nullptr);
      execv(python.c_str(), const_cast<char* const*>(argv.data()));
      _exit(127);
    }
    close(to_child[0]);
    close(from_child[1]);
    in_ = fdopen(to_child[1], "w");
    out_ = fdopen(from_child[0], "r");
    char line[256];
    if (fgets(line, sizeof line, out_) == nullptr || std::strncmp(line, "ready", 5) != 0)
      throw std::runtime_error("the reference did not start (" + python + " " + script + ")");
  }
  ~Reference() {
    std::fprintf(in_, "0\n");
    std::fclose(in_);
    std::fclose(out_);
    waitpid(pid_, nullptr, 0);
  }
  Turn run(int steps) {
    std::fprintf(in_, "%d\n", steps);
    std::fflush(in_);
    Turn t;
    if (std::fscanf(out_, "%lf %lf %lf", &t.cpu, &t.wall, &t.faults_per_step) != 3)
      throw std::runtime_error("the reference stopped answering");
    return t;
  }

 private:
  pid_t pid_ = -1;
  FILE* in_ = nullptr;
  FILE* out_ = nullptr;
};

// Raw little-endian file the reference reads: int64 B, C, H, W; x float32;
// target, action, position int64; belief float32 [B, H*W]; mask float32.
void write_batch(const Batch& b, const std::string& path) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  const int64_t dims[4] = {b.x.size(0), b.x.size(1), b.x.size(2), b.x.size(3)};
  f.write(reinterpret_cast<const char*>(dims), sizeof dims);
  for (const torch::Tensor& t : {b.x, b.target, b.action, b.position, b.belief, b.belief_mask}) {
    const torch::Tensor c = t.contiguous();
    f.write(static_cast<const char*>(c.data_ptr()),
            static_cast<std::streamsize>(c.numel() * static_cast<int64_t>(c.element_size())));
  }
  if (!f) throw std::runtime_error("cannot write " + path);
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

int usage(const char* msg) {
  std::fprintf(stderr,
               "sps_step_bench: %s\nusage: sps_step_bench --data FILE [--arch bel|nobel] "
               "[--rounds N] [--steps N] [--warmup N] [--reference SCRIPT|none] [--python PATH]\n"
               "       [--glibc-default-allocator] [--reference-tuned-allocator]\n",
               msg);
  return 2;
}

int run(int argc, char** argv) {
  std::string data, arch = "bel", python = "/usr/bin/python3";
  std::string reference = std::string(TOM_SOURCE_DIR) + "/bench/sps_reference.py";
  int rounds = 7, steps = 20, warmup = 30;
  bool glibc_default = false, reference_tuned = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--glibc-default-allocator") {
      glibc_default = true;
      continue;
    }
    if (a == "--reference-tuned-allocator") {
      reference_tuned = true;
      continue;
    }
    if (i + 1 >= argc) return usage(("missing value after " + a).c_str());
    const std::string v = argv[++i];
    try {
      if (a == "--data")
        data = v;
      else if (a == "--arch")
        arch = v;
      else if (a == "--rounds")
        rounds = std::stoi(v);
      else if (a == "--steps")
        steps = std::stoi(v);
      else if (a == "--warmup")
        warmup = std::stoi(v);
      else if (a == "--reference")
        reference = v;
      else if (a == "--python")
        python = v;
      else
        return usage(("unknown option " + a).c_str());
    } catch (const std::exception&) {
      return usage(("bad number for " + a + ": " + v).c_str());
    }
  }
  if (data.empty()) return usage("--data is required");
  if (arch != "bel" && arch != "nobel") return usage("--arch must be bel or nobel");
  if (rounds < 1 || steps < 1 || warmup < 0) return usage("rounds and steps must be >= 1");
  const bool beliefs = arch == "bel";

  configure_threads(1);
  if (!glibc_default) keep_freed_memory();  // as train() does
  const sim::Dataset d = sim::read_dataset(data);
  const Corpus corpus = make_corpus({&d}, "bench");
  TrainSettings s;
  s.arch = beliefs ? Arch::kBel : Arch::kNobel;
  const TrainData td = prepare_training(s, corpus);
  // The first batch of epoch 1, as train() draws it (shuffle stream 2).
  sim::Rng shuffle_rng(sim::derive_seed(s.seed, 2));
  std::vector<int64_t> order;
  shuffle_order(shuffle_rng, static_cast<int64_t>(td.train_refs.size()), &order);
  Batch real = make_batch(s.batch, corpus, s.window);
  std::vector<float> scratch(static_cast<size_t>(planes_for(s.window) * corpus.cells));
  fill_train_batch(corpus, td, s, order, 0, s.batch, augment_seed(s, 1), &real, scratch.data());
  const double nonzero = real.x.ne(0).to(torch::kFloat64).mean().item<double>();

  // The old benchmark's batch: dense N(0,1) planes, random labels.
  torch::manual_seed(1);
  Batch dense = make_batch(s.batch, corpus, s.window);
  dense.x = torch::randn_like(real.x);
  dense.target = torch::randint(0, corpus.cells, {s.batch}, torch::kInt64);
  dense.position = dense.target;
  dense.action = torch::randint(0, 9, {s.batch}, torch::kInt64);
  dense.belief = torch::softmax(torch::randn({s.batch, corpus.cells}), 1);
  dense.belief_mask = torch::ones({s.batch});

  std::vector<std::unique_ptr<Variant>> variants;
  variants.push_back(std::make_unique<Variant>("fused", beliefs, true, true, real));
  variants.push_back(std::make_unique<Variant>("separate", beliefs, false, true, real));
  variants.push_back(
      std::make_unique<Variant>("separate-autograd-penalty", beliefs, false, false, real));
  variants.push_back(
      std::make_unique<Variant>("fused-dense-random-input", beliefs, true, true, dense));

  std::unique_ptr<Reference> ref;
  std::string batch_file;
  if (reference != "none") {
    char tmpl[] = "/tmp/sps_step_bench_XXXXXX";
    const int fd = mkstemp(tmpl);
    if (fd < 0) throw std::runtime_error("mkstemp failed");
    close(fd);
    batch_file = tmpl;
    write_batch(real, batch_file);
    ref = std::make_unique<Reference>(python, reference, batch_file, beliefs, warmup,
                                      reference_tuned);
  }
  for (auto& v : variants) v->run(std::max(1, warmup));

  std::printf(
      "# arch %s, batch %d, %d rounds x %d steps per turn, %d warm-up steps, input "
      "planes non-zero %.3f, 1 intra-op thread; allocator: C++ %s, reference %s\n",
      arch.c_str(), s.batch, rounds, steps, warmup, nonzero,
      glibc_default ? "glibc default" : "keep_freed_memory",
      reference_tuned ? "same settings (GLIBC_TUNABLES)" : "glibc default");
  const size_t nv = variants.size() + (ref ? 1 : 0);
  std::vector<std::string> names;
  if (ref) names.push_back("reference");
  for (auto& v : variants) names.push_back(v->name);
  std::vector<std::vector<Turn>> turns(nv);
  for (int r = 0; r < rounds; ++r) {
    for (size_t k = 0; k < nv; ++k) {
      const size_t i = (k + static_cast<size_t>(r)) % nv;  // rotate who goes first
      const Turn t = (ref && i == 0) ? ref->run(steps) : variants[i - (ref ? 1 : 0)]->run(steps);
      turns[i].push_back(t);
      std::printf("round %d %-28s %8.1f samples/CPU-s %8.1f samples/s wall %6.0f faults/step\n",
                  r + 1, names[i].c_str(), steps * s.batch / t.cpu, steps * s.batch / t.wall,
                  t.faults_per_step);
      std::fflush(stdout);
    }
  }
  const bool has_ref = ref != nullptr;
  ref.reset();
  if (!batch_file.empty()) std::remove(batch_file.c_str());

  std::printf("\n%-28s %12s %18s %12s %22s\n", "variant", "median", "min-max", "wall median",
              "ratio to ref (min-max)");
  for (size_t i = 0; i < nv; ++i) {
    std::vector<double> cpu, wall, ratio;
    for (size_t r = 0; r < turns[i].size(); ++r) {
      cpu.push_back(steps * s.batch / turns[i][r].cpu);
      wall.push_back(steps * s.batch / turns[i][r].wall);
      if (has_ref) ratio.push_back(turns[0][r].cpu / turns[i][r].cpu);
    }
    char rs[64] = "-";
    if (has_ref) {
      std::snprintf(rs, sizeof rs, "%.2f (%.2f-%.2f)", median(ratio),
                    *std::min_element(ratio.begin(), ratio.end()),
                    *std::max_element(ratio.begin(), ratio.end()));
    }
    std::printf("%-28s %12.1f %8.1f-%-9.1f %12.1f %22s\n", names[i].c_str(), median(cpu),
                *std::min_element(cpu.begin(), cpu.end()),
                *std::max_element(cpu.begin(), cpu.end()), median(wall), rs);
  }
  return 0;
}

}  // namespace
}  // namespace tom::sps

int main(int argc, char** argv) {
  try {
    return tom::sps::run(argc, argv);
  } catch (const tom::InputError& e) {
    std::fprintf(stderr, "sps_step_bench: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sps_step_bench: %s\n", e.what());
    return 1;
  }
}
