// The single-thread SGEMM rate as the machine's practical peak, the
// network's FLOPs per sample, and an op-level profile of the training step
// (a random batch, CE on target / next position / action, batch-mean KL for
// bel, summed L1 0.005 + L2 0.001 over the weights, Adam 1e-3). Samples per
// second against the PyTorch reference: sps_step_bench.
//
//   ./sps_train_bench                       # peak and FLOPs
//   SPS_PROFILE=/tmp/trace.json ./sps_train_bench --benchmark_filter=none
//       writes a LibTorch profiler trace of 30 bel steps (op-level time)
#include <benchmark/benchmark.h>

#include <torch/csrc/autograd/profiler_legacy.h>
#include <cstdlib>

#include "sps/api.h"
#include "sps/loss.h"
#include "sps/net.h"
#include "sps/pipeline.h"

namespace tom::sps {
namespace {

constexpr int64_t kSide = 11;
constexpr int64_t kCells = kSide * kSide;

struct Step {
  SpsNet net;
  torch::optim::Adam opt;
  std::vector<torch::Tensor> weights;
  Batch b;
  Step(bool beliefs, bool fused, int64_t batch, bool channels_last = false)
      : net((torch::manual_seed(0), SpsNet(SpsOptions(kSide, kSide).beliefs(beliefs)))),
        opt(net->parameters(), torch::optim::AdamOptions(1e-3)),
        weights(penalised_weights(net)) {
    net->fused = fused;
    net->train();
    if (channels_last) {
      torch::NoGradGuard g;
      for (auto& p : net->parameters()) {
        if (p.dim() == 4) p.set_data(p.data().contiguous(at::MemoryFormat::ChannelsLast));
      }
    }
    b.x = torch::randn({batch, 20, kSide, kSide});
    if (channels_last) b.x = b.x.contiguous(at::MemoryFormat::ChannelsLast);
    b.target = torch::randint(0, kCells, {batch}, torch::kInt64);
    b.position = b.target;
    b.action = torch::randint(0, 9, {batch}, torch::kInt64);
    b.belief = torch::softmax(torch::randn({batch, kCells}), 1);
    b.belief_mask = torch::ones({batch});
  }
  bool analytic_penalty = true;  // false: L1/L2 through autograd, as the reference does
  void run() {
    opt.zero_grad();
    const LossTerms lt = compute_loss(net->forward(b.x), b, weights, 0.005, 0.001,
                                      RegReduction::kSum, !analytic_penalty);
    lt.total.backward();
    if (analytic_penalty) add_penalty_grad(weights, 0.005, 0.001, RegReduction::kSum);
    opt.step();
  }
};

// Multiply-adds of one forward pass, x2 for FLOPs (convs, linears; the
// element-wise work is small next to them).
double forward_flops(bool beliefs) {
  auto conv = [](double in, double out, double k) { return 2.0 * kCells * in * out * k * k; };
  const double torso = conv(20, 32, 3) + 4 * conv(32, 32, 3);
  const double map_head = conv(32, 32, 3) + conv(32, 16, 3) + 2.0 * 16 * kCells * kCells +
                          conv(16, 4, 3) + conv(4, 1, 1);
  const double action_head = conv(32, 32, 3) + 2.0 * (32 * 32 + 32 * 9);
  return torso + (beliefs ? 3 : 2) * map_head + action_head;
}

// The step comparison against the PyTorch reference lives in
// sps_step_bench (interleaved, on a real batch); this one only gives the
// FLOP count next to the machine's peak.
void BM_ForwardFlops(benchmark::State& state) {
  const bool beliefs = state.range(0) != 0;
  for (auto _ : state) benchmark::DoNotOptimize(forward_flops(beliefs));
  state.SetLabel(beliefs ? "bel" : "nobel");
  state.counters["fwd_MFLOP_per_sample"] = forward_flops(beliefs) * 1e-6;
  state.counters["train_MFLOP_per_sample"] = 3.0 * forward_flops(beliefs) * 1e-6;
}
BENCHMARK(BM_ForwardFlops)->ArgName("bel")->Arg(1)->Arg(0)->Iterations(1);

// Single-thread SGEMM (512^3) through LibTorch's BLAS: the practical peak.
void BM_PeakSgemm(benchmark::State& state) {
  configure_threads(1);
  const torch::Tensor a = torch::randn({512, 512}), b = torch::randn({512, 512});
  torch::Tensor c = torch::empty({512, 512});
  for (auto _ : state) {
    torch::mm_out(c, a, b);
    benchmark::DoNotOptimize(c.data_ptr<float>());
  }
  state.counters["GFLOP_per_s"] = benchmark::Counter(2.0 * 512 * 512 * 512 * 1e-9,
                                                     benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_PeakSgemm)->Unit(benchmark::kMillisecond)->MinTime(2.0);

void profile(const char* path) {
  configure_threads(1);
  keep_freed_memory();  // as train() does
  Step step(true, true, 32);
  for (int i = 0; i < 10; ++i) step.run();
  torch::autograd::profiler::RecordProfile guard(path);
  for (int i = 0; i < 30; ++i) step.run();
}

}  // namespace
}  // namespace tom::sps

int main(int argc, char** argv) {
  if (const char* p = std::getenv("SPS_PROFILE")) tom::sps::profile(p);
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
