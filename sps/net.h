// The SPS network (SPEC §5) as LibTorch modules. Private header: it includes
// torch; the public, torch-free API is sps/api.h.
#pragma once

#include <torch/torch.h>

namespace tom::sps {

constexpr double kLeakySlope = 0.01;   // leaky ReLU slope everywhere
constexpr int64_t kChannels = 32;      // torso width
constexpr int64_t kHeadChannels = 16;  // map head's second conv
constexpr int64_t kSideChannels = 4;   // map head's small conv branch
constexpr int64_t kActions = 9;

struct SpsOptions {
  SpsOptions(int64_t height, int64_t width) : height_(height), width_(width) {}
  TORCH_ARG(int64_t, height);
  TORCH_ARG(int64_t, width);
  TORCH_ARG(int64_t, in_planes) = 20;
  TORCH_ARG(bool, beliefs) = true;  // true: `bel` (with the belief head)
  TORCH_ARG(double, dropout) = 0;   // before each map head's linear layer, in training only
};

// conv-BN-leakyReLU-conv-BN, plus the input, leaky ReLU.
class ResBlockImpl : public torch::nn::Module {
 public:
  explicit ResBlockImpl(int64_t channels);
  torch::Tensor forward(const torch::Tensor& x);

  torch::nn::Conv2d conv1{nullptr}, conv2{nullptr};
  torch::nn::BatchNorm2d bn1{nullptr}, bn2{nullptr};
};
TORCH_MODULE(ResBlock);

// Target, next-position or belief head: 121 logits for an 11x11 map.
class MapHeadImpl : public torch::nn::Module {
 public:
  MapHeadImpl(int64_t channels, int64_t cells, double dropout = 0);
  torch::Tensor forward(const torch::Tensor& x);
  // The part after the first conv and its activation (for the fused path).
  torch::Tensor forward_after_a(const torch::Tensor& a_out);

  torch::nn::Conv2d a{nullptr}, b{nullptr}, c{nullptr}, d{nullptr};
  torch::nn::Linear fc{nullptr};
  double dropout = 0;
};
TORCH_MODULE(MapHead);

// Next-action head: conv, global average pool, two linear layers, 9 logits.
class ActionHeadImpl : public torch::nn::Module {
 public:
  explicit ActionHeadImpl(int64_t channels);
  torch::Tensor forward(const torch::Tensor& x);
  torch::Tensor forward_after_conv(const torch::Tensor& conv_out);

  torch::nn::Conv2d conv{nullptr};
  torch::nn::Linear fc1{nullptr}, fc2{nullptr};
};
TORCH_MODULE(ActionHead);

struct SpsOutput {
  torch::Tensor target;    // [B, cells] logits
  torch::Tensor position;  // [B, cells] logits of p_{t+1}
  torch::Tensor belief;    // [B, cells] logits; undefined for `nobel`
  torch::Tensor action;    // [B, 9] logits
};

// Torso + heads. `fused` (default) evaluates the four head convs that read
// the torso output as one convolution with concatenated weights: the same
// function and the same parameters, one larger GEMM instead of four small
// ones (see docs/performance.md). Not thread-safe (modules never are).
class SpsNetImpl : public torch::nn::Module {
 public:
  explicit SpsNetImpl(const SpsOptions& options);
  SpsOutput forward(const torch::Tensor& x);

  SpsOptions options;
  bool fused = true;
  torch::nn::Conv2d stem{nullptr};
  torch::nn::BatchNorm2d stem_bn{nullptr};
  ResBlock block1{nullptr}, block2{nullptr};
  MapHead target{nullptr}, position{nullptr}, belief{nullptr};
  ActionHead action{nullptr};
};
TORCH_MODULE(SpsNet);

}  // namespace tom::sps
