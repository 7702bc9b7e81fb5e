#include "sps/net.h"

namespace tom::sps {

namespace F = torch::nn::functional;

namespace {

torch::nn::Conv2dOptions conv3(int64_t in, int64_t out) {
  return torch::nn::Conv2dOptions(in, out, 3).padding(1);
}

torch::Tensor leaky(const torch::Tensor& x) {
  return F::leaky_relu(x, F::LeakyReLUFuncOptions().negative_slope(kLeakySlope));
}

}  // namespace

ResBlockImpl::ResBlockImpl(int64_t channels)
    : conv1(register_module("conv1", torch::nn::Conv2d(conv3(channels, channels)))),
      conv2(register_module("conv2", torch::nn::Conv2d(conv3(channels, channels)))),
      bn1(register_module("bn1", torch::nn::BatchNorm2d(channels))),
      bn2(register_module("bn2", torch::nn::BatchNorm2d(channels))) {}

torch::Tensor ResBlockImpl::forward(const torch::Tensor& x) {
  torch::Tensor h = leaky(bn1(conv1(x)));
  h = bn2(conv2(h));
  return leaky(h + x);
}

MapHeadImpl::MapHeadImpl(int64_t channels, int64_t cells, double p)
    : a(register_module("a", torch::nn::Conv2d(conv3(channels, channels)))),
      b(register_module("b", torch::nn::Conv2d(conv3(channels, kHeadChannels)))),
      c(register_module("c", torch::nn::Conv2d(conv3(kHeadChannels, kSideChannels)))),
      d(register_module("d", torch::nn::Conv2d(torch::nn::Conv2dOptions(kSideChannels, 1, 1)))),
      fc(register_module("fc", torch::nn::Linear(kHeadChannels * cells, cells))),
      dropout(p) {}

torch::Tensor MapHeadImpl::forward_after_a(const torch::Tensor& a_out) {
  const torch::Tensor h = leaky(b(a_out));
  torch::Tensor flat = h.flatten(1);
  // Draws from the global generator (seeded and checkpointed by the trainer).
  if (dropout > 0 && is_training()) flat = F::dropout(flat, F::DropoutFuncOptions().p(dropout));
  return fc(flat) + d(leaky(c(h))).flatten(1);
}

torch::Tensor MapHeadImpl::forward(const torch::Tensor& x) {
  return forward_after_a(leaky(a(x)));
}

ActionHeadImpl::ActionHeadImpl(int64_t channels)
    : conv(register_module("conv", torch::nn::Conv2d(conv3(channels, channels)))),
      fc1(register_module("fc1", torch::nn::Linear(channels, channels))),
      fc2(register_module("fc2", torch::nn::Linear(channels, kActions))) {}

torch::Tensor ActionHeadImpl::forward_after_conv(const torch::Tensor& conv_out) {
  const torch::Tensor pooled = conv_out.mean({2, 3});
  return fc2(leaky(fc1(pooled)));
}

torch::Tensor ActionHeadImpl::forward(const torch::Tensor& x) {
  return forward_after_conv(leaky(conv(x)));
}

SpsNetImpl::SpsNetImpl(const SpsOptions& opts)
    : options(opts),
      stem(register_module("stem", torch::nn::Conv2d(conv3(opts.in_planes(), kChannels)))),
      stem_bn(register_module("stem_bn", torch::nn::BatchNorm2d(kChannels))),
      block1(register_module("block1", ResBlock(kChannels))),
      block2(register_module("block2", ResBlock(kChannels))),
      target(register_module("target",
                             MapHead(kChannels, opts.height() * opts.width(), opts.dropout()))),
      position(register_module("position",
                               MapHead(kChannels, opts.height() * opts.width(), opts.dropout()))),
      action(register_module("action", ActionHead(kChannels))) {
  if (opts.beliefs())
    belief =
        register_module("belief", MapHead(kChannels, opts.height() * opts.width(), opts.dropout()));
}

SpsOutput SpsNetImpl::forward(const torch::Tensor& x) {
  torch::Tensor h = leaky(stem_bn(stem(x)));
  h = block2(block1(h));
  SpsOutput out;
  if (!fused) {
    out.target = target(h);
    out.position = position(h);
    if (belief) out.belief = belief(h);
    out.action = action(h);
    return out;
  }
  std::vector<torch::Tensor> w = {target->a->weight, position->a->weight, action->conv->weight};
  std::vector<torch::Tensor> b = {target->a->bias, position->a->bias, action->conv->bias};
  if (belief) {
    w.push_back(belief->a->weight);
    b.push_back(belief->a->bias);
  }
  const torch::Tensor all =
      leaky(F::conv2d(h, torch::cat(w), F::Conv2dFuncOptions().bias(torch::cat(b)).padding(1)));
  const std::vector<torch::Tensor> parts = all.split(kChannels, 1);
  out.target = target->forward_after_a(parts[0]);
  out.position = position->forward_after_a(parts[1]);
  out.action = action->forward_after_conv(parts[2]);
  if (belief) out.belief = belief->forward_after_a(parts[3]);
  return out;
}

}  // namespace tom::sps
