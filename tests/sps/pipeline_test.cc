// The trainer's data side (sps/pipeline.*) and the allocator setting it owns.
#include "sps/pipeline.h"

#include <gtest/gtest.h>
#include <sys/resource.h>

#include <thread>

#include "sps/encoding.h"
#include "sps/net.h"
#include "tests/sps/fixture.h"

namespace tom::sps {
namespace {

long minor_faults() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_minflt;
}

TEST(Pipeline, TheSameEpochAndSeedFillTheSameBatchAndAnotherEpochDrawsOtherDistractors) {
  const sim::Dataset d = testing::make_dataset(4, 5, 101);
  const Corpus c = make_corpus({&d}, "test");
  TrainSettings s;
  s.validation_maps = 1;
  const TrainData td = prepare_training(s, c);
  ASSERT_GT(td.train_refs.size(), 8u);
  std::vector<int64_t> order;
  sim::Rng rng(7);
  shuffle_order(rng, static_cast<int64_t>(td.train_refs.size()), &order);
  std::vector<float> scratch(static_cast<size_t>(planes_for(s.window) * c.cells));
  auto fill = [&](int epoch) {
    Batch b = make_batch(8, c, s.window);
    fill_train_batch(c, td, s, order, 0, 8, augment_seed(s, epoch), &b, scratch.data());
    return b;
  };
  const Batch a = fill(1), again = fill(1), other = fill(2);
  EXPECT_TRUE(torch::equal(a.x, again.x));
  EXPECT_TRUE(torch::equal(a.target, again.target));
  EXPECT_FALSE(torch::equal(a.x, other.x));
  // One-hot planes: every input value is 0 or 1.
  EXPECT_TRUE(a.x.eq(0).logical_or(a.x.eq(1)).all().item<bool>());
}

TEST(Pipeline, WithTwoDrawsPerSampleAnEpochSeesEverySampleTwiceWithOtherDistractors) {
  const sim::Dataset d = testing::make_dataset(4, 5, 101);
  const Corpus c = make_corpus({&d}, "test");
  TrainSettings s;
  s.validation_maps = 1;
  s.symmetry = false;  // so that only the distractors can differ between draws
  const TrainData td = prepare_training(s, c);
  const int64_t n = static_cast<int64_t>(td.train_refs.size());
  ASSERT_GT(n, 8);
  // Draws 0..7 and n..n+7: the same eight samples, second draws.
  std::vector<int64_t> order(16);
  for (int64_t i = 0; i < 8; ++i) {
    order[static_cast<size_t>(i)] = i;
    order[static_cast<size_t>(8 + i)] = n + i;
  }
  std::vector<float> scratch(static_cast<size_t>(planes_for(s.window) * c.cells));
  Batch first = make_batch(8, c, s.window), second = make_batch(8, c, s.window);
  fill_train_batch(c, td, s, order, 0, 8, augment_seed(s, 1), &first, scratch.data());
  fill_train_batch(c, td, s, order, 8, 8, augment_seed(s, 1), &second, scratch.data());
  EXPECT_TRUE(torch::equal(first.target, second.target));
  EXPECT_TRUE(torch::equal(first.action, second.action));
  // The object planes depend on the draw (in at least one of the eight
  // samples); every other plane does not.
  using torch::indexing::Slice;
  const auto objects = [](const Batch& b) {
    return b.x.index({Slice(), Slice(kObjectPlane, kObjectPlane + kObjects)});
  };
  const auto rest = [](const Batch& b) {
    return torch::cat({b.x.index({Slice(), Slice(0, kObjectPlane)}),
                       b.x.index({Slice(), Slice(kObjectPlane + kObjects, torch::indexing::None)})},
                      1);
  };
  EXPECT_FALSE(torch::equal(objects(first), objects(second)));
  EXPECT_TRUE(torch::equal(rest(first), rest(second)));
  // Draws below n are the samples themselves, whatever the setting: one draw
  // per sample fills the same bytes as before the setting existed.
  TrainSettings two = s;
  two.distractor_draws = 2;
  Batch again = make_batch(8, c, s.window);
  fill_train_batch(c, td, two, order, 0, 8, augment_seed(s, 1), &again, scratch.data());
  EXPECT_TRUE(torch::equal(again.x, first.x));
}

// glibc's defaults hand a step's temporaries back to the kernel, so the
// next step faults them in again (~2,000 faults per bel step of 32, about
// half the step's time; docs/performance.md). After keep_freed_memory() the
// heap keeps them.
TEST(Pipeline, AfterKeepFreedMemoryATrainingStepNoLongerFaultsItsTemporariesIn) {
  keep_freed_memory();
  configure_threads(1);
  torch::manual_seed(0);
  SpsNet net(SpsOptions(11, 11).beliefs(true));
  torch::optim::Adam opt(net->parameters(), torch::optim::AdamOptions(1e-3));
  const std::vector<torch::Tensor> weights = penalised_weights(net);
  Batch b;
  b.x = torch::randn({32, 20, 11, 11});
  b.target = torch::randint(0, 121, {32}, torch::kInt64);
  b.position = b.target;
  b.action = torch::randint(0, 9, {32}, torch::kInt64);
  b.belief = torch::softmax(torch::randn({32, 121}), 1);
  b.belief_mask = torch::ones({32});
  auto step = [&] {
    const LossTerms lt =
        compute_loss(net->forward(b.x), b, weights, 0.005, 0.001, RegReduction::kSum, false);
    opt.zero_grad();
    lt.total.backward();
    add_penalty_grad(weights, 0.005, 0.001, RegReduction::kSum);
    opt.step();
  };
  // On the calling thread (tomsweep train) and on another thread, whose
  // heap is one of glibc's per-thread arenas (a worker's job thread).
  auto faults_per_step = [&] {
    for (int i = 0; i < 5; ++i) step();
    const long before = minor_faults();
    for (int i = 0; i < 10; ++i) step();
    return (minor_faults() - before) / 10;
  };
  EXPECT_LT(faults_per_step(), 200);
  long in_thread = -1;
  std::thread([&] { in_thread = faults_per_step(); }).join();
  EXPECT_LT(in_thread, 200);
}

}  // namespace
}  // namespace tom::sps
