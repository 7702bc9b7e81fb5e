// The SPS network's shapes, parameter counts and fused head path (SPEC §5).
#include "sps/net.h"

#include <gtest/gtest.h>

namespace tom::sps {
namespace {

int64_t count_parameters(SpsNet& net) {
  int64_t n = 0;
  for (const auto& p : net->parameters()) n += p.numel();
  return n;
}

// Hand count for an 11x11 map (121 cells), weights + biases:
int64_t conv(int64_t in, int64_t out, int64_t k) {
  return in * out * k * k + out;
}
constexpr int64_t kBn = 2 * 32;  // batch-norm scale and shift
int64_t expected(bool beliefs) {
  const int64_t torso = conv(20, 32, 3) + kBn + 2 * (2 * conv(32, 32, 3) + 2 * kBn);
  const int64_t map_head =
      conv(32, 32, 3) + conv(32, 16, 3) + (16 * 121 * 121 + 121) + conv(16, 4, 3) + conv(4, 1, 1);
  const int64_t action_head = conv(32, 32, 3) + (32 * 32 + 32) + (32 * 9 + 9);
  return torso + (beliefs ? 3 : 2) * map_head + action_head;
}

TEST(SpsNet, HandCountedParametersMatchBothArchitectures) {
  // 5,856 torso stem + 37,248 blocks; 248,834 per map head; 10,601 action head.
  EXPECT_EQ(expected(true), 800207);
  EXPECT_EQ(expected(false), 551373);
  SpsNet bel(SpsOptions(11, 11).beliefs(true));
  SpsNet nobel(SpsOptions(11, 11).beliefs(false));
  EXPECT_EQ(count_parameters(bel), expected(true));
  EXPECT_EQ(count_parameters(nobel), expected(false));
}

TEST(SpsNet, OutputsHaveOneLogitPerCellAndPerAction) {
  torch::manual_seed(0);
  SpsNet bel(SpsOptions(11, 11).beliefs(true));
  const SpsOutput o = bel->forward(torch::randn({5, 20, 11, 11}));
  EXPECT_EQ(o.target.sizes(), (std::vector<int64_t>{5, 121}));
  EXPECT_EQ(o.position.sizes(), (std::vector<int64_t>{5, 121}));
  EXPECT_EQ(o.belief.sizes(), (std::vector<int64_t>{5, 121}));
  EXPECT_EQ(o.action.sizes(), (std::vector<int64_t>{5, 9}));
  SpsNet nobel(SpsOptions(7, 9).beliefs(false));
  const SpsOutput n = nobel->forward(torch::randn({3, 20, 7, 9}));
  EXPECT_FALSE(n.belief.defined());
  EXPECT_EQ(n.target.sizes(), (std::vector<int64_t>{3, 63}));
  EXPECT_EQ(n.action.sizes(), (std::vector<int64_t>{3, 9}));
}

TEST(SpsNet, FusedHeadConvolutionComputesTheSameFunctionAndGradients) {
  torch::manual_seed(3);
  SpsNet net(SpsOptions(11, 11).beliefs(true));
  const torch::Tensor x = torch::randn({4, 20, 11, 11});
  auto run = [&](bool fused) {
    net->fused = fused;
    net->zero_grad();
    const SpsOutput o = net->forward(x);
    (o.target.square().sum() + o.position.sum() + o.belief.abs().sum() + o.action.square().sum())
        .backward();
    std::vector<torch::Tensor> g;
    for (const auto& p : net->parameters()) g.push_back(p.grad().clone());
    return std::make_pair(o, g);
  };
  const auto [fo, fg] = run(true);
  const auto [uo, ug] = run(false);
  EXPECT_TRUE(torch::allclose(fo.target, uo.target, 1e-4, 1e-5));
  EXPECT_TRUE(torch::allclose(fo.position, uo.position, 1e-4, 1e-5));
  EXPECT_TRUE(torch::allclose(fo.belief, uo.belief, 1e-4, 1e-5));
  EXPECT_TRUE(torch::allclose(fo.action, uo.action, 1e-4, 1e-5));
  ASSERT_EQ(fg.size(), ug.size());
  for (size_t i = 0; i < fg.size(); ++i)
    EXPECT_TRUE(torch::allclose(fg[i], ug[i], 1e-3, 1e-4)) << i;
}

TEST(SpsNet, DropoutChangesOnlyTrainingOutputsAndIsSeeded) {
  torch::manual_seed(5);
  SpsNet plain(SpsOptions(11, 11).beliefs(true));
  torch::manual_seed(5);
  SpsNet dropped(SpsOptions(11, 11).beliefs(true).dropout(0.5));
  const torch::Tensor x = torch::randn({4, 20, 11, 11});
  plain->eval();
  dropped->eval();
  EXPECT_TRUE(torch::equal(plain->forward(x).target, dropped->forward(x).target))
      << "evaluation never drops";
  plain->train();
  dropped->train();
  torch::manual_seed(9);
  const torch::Tensor a = dropped->forward(x).target;
  torch::manual_seed(9);
  const torch::Tensor b = dropped->forward(x).target;
  EXPECT_TRUE(torch::equal(a, b)) << "the same generator state drops the same units";
  EXPECT_FALSE(torch::equal(a, plain->forward(x).target));
}

}  // namespace
}  // namespace tom::sps
