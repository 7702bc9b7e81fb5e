// Training, checkpoints, the belief-loss mask, bad input and evaluation.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>

#include "sim/base/error.h"
#include "sps/api.h"
#include "sps/loss.h"
#include "sps/net.h"
#include "tests/crash_child.h"
#include "tests/sps/fixture.h"
#include "tests/support/files.h"

namespace tom::sps {
namespace {

namespace fs = std::filesystem;

// A fresh directory per test.
std::string scratch(const std::string& name) {
  return test::fresh_dir("sps_" + name);
}

TrainSettings quick(Arch arch, int epochs) {
  TrainSettings s;
  s.arch = arch;
  s.lr = 0.001;
  s.seed = 11;
  s.max_epochs = epochs;
  s.min_epochs = epochs;  // run every epoch: the tests compare whole runs
  s.patience = 1;
  s.milestones = {2};
  s.validation_maps = 1;
  return s;
}

// Every parameter and buffer of a model file written by train().
std::vector<torch::Tensor> model_tensors(const std::string& path) {
  torch::serialize::InputArchive ar, model;
  ar.load_from(path);
  ar.read("model", model);
  c10::IValue meta;
  ar.read("meta", meta);
  const auto j = nlohmann::json::parse(meta.toStringRef());
  SpsNet net(SpsOptions(j["height"].get<int64_t>(), j["width"].get<int64_t>())
                 .beliefs(j["settings"]["arch"] == "bel"));
  net->load(model);
  std::vector<torch::Tensor> out;
  for (const auto& p : net->parameters()) out.push_back(p.detach().clone());
  for (const auto& b : net->buffers()) out.push_back(b.detach().clone());
  return out;
}

bool identical(const std::vector<torch::Tensor>& a, const std::vector<torch::Tensor>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (!a[i].sizes().equals(b[i].sizes()) || !torch::equal(a[i], b[i])) return false;
  }
  return true;
}

// The run JSON without what may differ between identical trainings: timing,
// the model path, and where a run resumed from.
nlohmann::json without_timing(nlohmann::json run) {
  for (auto& h : run["history"]) {
    h.erase("samples_per_s");
    h.erase("cpu_seconds");
  }
  run.erase("model");
  run.erase("resumed_from_epoch");
  return run;
}

TrainHooks hooks(std::function<void(const EpochReport&)> on_epoch,
                 const std::atomic<bool>* cancel = nullptr,
                 std::function<void(const BatchProgress&)> on_progress = {}) {
  TrainHooks h;
  h.on_epoch = std::move(on_epoch);
  h.cancel = cancel;
  h.on_progress = std::move(on_progress);
  return h;
}

class Trainer : public ::testing::Test {
 protected:
  sim::Dataset own = testing::make_dataset(4, 5, 101);
  sim::Dataset other = testing::make_dataset(3, 5, 202, /*own=*/false);
};

TEST_F(Trainer, SameSeedGivesIdenticalWeightsAndAnotherSeedDoesNot) {
  const std::string dir = scratch("seed");
  const TrainSettings s = quick(Arch::kBel, 2);
  const nlohmann::json a = train(s, {&own}, dir + "/a.pt");
  const nlohmann::json b = train(s, {&own}, dir + "/b.pt");
  TrainSettings s2 = s;
  s2.seed = 12;
  train(s2, {&own}, dir + "/c.pt");
  EXPECT_TRUE(identical(model_tensors(dir + "/a.pt"), model_tensors(dir + "/b.pt")));
  EXPECT_FALSE(identical(model_tensors(dir + "/a.pt"), model_tensors(dir + "/c.pt")));
  EXPECT_EQ(without_timing(a), without_timing(b));
  EXPECT_EQ(a["epochs_run"], 2);
  EXPECT_EQ(a["history"].size(), 2u);
  for (const char* k : {"target", "action", "position", "belief", "l1", "l2"}) {
    EXPECT_TRUE(a["history"][0]["loss"].contains(k)) << k;
  }
  EXPECT_GT(a["history"][0]["loss"]["belief"].get<double>(), 0.0);
}

TEST_F(Trainer, ALongerWindowAndSymmetryAugmentationTrainDeterministicallyAndEvaluate) {
  const std::string dir = scratch("window");
  TrainSettings s = quick(Arch::kBel, 2);
  s.window = 8;
  s.symmetry = true;
  train(s, {&own}, dir + "/a.pt");
  train(s, {&own}, dir + "/b.pt");
  EXPECT_TRUE(identical(model_tensors(dir + "/a.pt"), model_tensors(dir + "/b.pt")));
  TrainSettings plain = s;
  plain.symmetry = false;
  train(plain, {&own}, dir + "/c.pt");
  EXPECT_FALSE(identical(model_tensors(dir + "/a.pt"), model_tensors(dir + "/c.pt")));
  sim::Dataset test = testing::make_dataset(2, 4, 505);
  const nlohmann::json m = evaluate(dir + "/a.pt", {&test}, {"global", "hidden"}, 3);
  EXPECT_EQ(m["window"], 8);
  EXPECT_TRUE(m["conditions"]["hidden"]["bound"].is_number());
  // The window must fit the data: 100 steps exceed the data's step cap (60).
  s.window = 61;
  EXPECT_THROW(train(s, {&own}, dir + "/d.pt"), InputError);
}

TEST_F(Trainer, TwoDistractorDrawsPerSampleDoubleAnEpochsRowsAndTrainDeterministically) {
  const std::string dir = scratch("draws");
  TrainSettings s = quick(Arch::kBel, 1);
  s.batch = 8;
  const nlohmann::json one = train(s, {&own}, dir + "/one.pt");
  s.distractor_draws = 2;
  std::vector<BatchProgress> beats;
  const nlohmann::json a =
      train(s, {&own}, dir + "/a.pt", "",
            hooks({}, nullptr, [&](const BatchProgress& p) { beats.push_back(p); }));
  train(s, {&own}, dir + "/b.pt");
  const int64_t n = one["train_samples"].get<int64_t>();
  EXPECT_EQ(one["epoch_draws"].get<int64_t>(), n);
  EXPECT_EQ(a["train_samples"].get<int64_t>(), n);
  EXPECT_EQ(a["epoch_draws"].get<int64_t>(), 2 * n);
  ASSERT_FALSE(beats.empty());
  EXPECT_EQ(beats.front().samples_total, 2 * n);
  EXPECT_TRUE(identical(model_tensors(dir + "/a.pt"), model_tensors(dir + "/b.pt")));
  EXPECT_FALSE(identical(model_tensors(dir + "/a.pt"), model_tensors(dir + "/one.pt")));
}

TEST_F(Trainer, InterruptedRunResumesFromItsCheckpointAndEndsBitIdentical) {
  const std::string dir = scratch("resume");
  TrainSettings s = quick(Arch::kBel, 4);
  s.min_epochs = 0;
  s.patience = 10;
  const nlohmann::json whole = train(s, {&own, &other}, dir + "/whole.pt");

  std::atomic<bool> stop{false};
  const nlohmann::json first = train(s, {&own, &other}, dir + "/parts.pt", dir + "/ckpt",
                                     hooks(
                                         [&](const EpochReport& r) {
                                           if (r.epoch == 2) stop = true;
                                         },
                                         &stop));
  EXPECT_TRUE(first["cancelled"].get<bool>());
  EXPECT_EQ(first["epochs_run"], 2);
  EXPECT_FALSE(fs::exists(dir + "/parts.pt"));

  std::vector<int> resumed_epochs;
  const nlohmann::json second =
      train(s, {&own, &other}, dir + "/parts.pt", dir + "/ckpt",
            hooks([&](const EpochReport& r) { resumed_epochs.push_back(r.epoch); }));
  EXPECT_EQ(resumed_epochs, (std::vector<int>{3, 4}));
  EXPECT_EQ(whole["resumed_from_epoch"], 0);
  EXPECT_EQ(second["resumed_from_epoch"], 2);
  EXPECT_FALSE(second["cancelled"].get<bool>());
  EXPECT_TRUE(identical(model_tensors(dir + "/whole.pt"), model_tensors(dir + "/parts.pt")));
  EXPECT_EQ(without_timing(whole), without_timing(second));
}

TEST_F(Trainer, CancelMidEpochDropsThatEpochAndTheResumedRunIsStillIdentical) {
  const std::string dir = scratch("resume_mid");
  TrainSettings s = quick(Arch::kBel, 3);
  s.batch = 8;  // several batches per epoch
  const nlohmann::json whole = train(s, {&own}, dir + "/whole.pt");

  std::atomic<bool> stop{false};
  std::vector<BatchProgress> beats;
  const nlohmann::json first = train(s, {&own}, dir + "/parts.pt", dir + "/ckpt",
                                     hooks({}, &stop, [&](const BatchProgress& p) {
                                       beats.push_back(p);
                                       if (p.epoch == 2)
                                         stop = true;  // epoch 2 stops after its first batch
                                     }));
  EXPECT_TRUE(first["cancelled"].get<bool>());
  EXPECT_EQ(first["epochs_run"], 1);
  ASSERT_EQ(beats.size(), 2u);
  EXPECT_EQ(beats[0].epoch, 1);
  EXPECT_EQ(beats[0].samples_done, 0);
  EXPECT_EQ(beats[0].samples_total, whole["train_samples"].get<int64_t>());

  const nlohmann::json second = train(s, {&own}, dir + "/parts.pt", dir + "/ckpt");
  EXPECT_EQ(second["epochs_run"], 3);
  EXPECT_EQ(second["resumed_from_epoch"], 1);
  EXPECT_TRUE(identical(model_tensors(dir + "/whole.pt"), model_tensors(dir + "/parts.pt")));
  EXPECT_EQ(without_timing(whole), without_timing(second));
}

TEST_F(Trainer, ADamagedCheckpointIsNotResumedAndTrainingStartsOver) {
  const std::string dir = scratch("damaged_ckpt");
  TrainSettings s = quick(Arch::kBel, 3);
  s.min_epochs = 0;
  s.patience = 10;
  const nlohmann::json whole = train(s, {&own}, dir + "/whole.pt");
  std::atomic<bool> stop{false};
  train(s, {&own}, dir + "/parts.pt", dir + "/ckpt",
        hooks(
            [&](const EpochReport& r) {
              if (r.epoch == 2) stop = true;
            },
            &stop));
  const std::string ckpt = dir + "/ckpt/checkpoint.pt";
  ASSERT_TRUE(fs::exists(ckpt + ".sum"));
  {
    // Four bytes in the middle zeroed: the archive may still load.
    std::fstream f(ckpt, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(fs::file_size(ckpt) / 2));
    f.write("\0\0\0\0", 4);
  }
  const nlohmann::json again = train(s, {&own}, dir + "/parts.pt", dir + "/ckpt");
  EXPECT_EQ(again["resumed_from_epoch"], 0) << "the damaged checkpoint was resumed";
  EXPECT_EQ(again["epochs_run"], 3);
  EXPECT_TRUE(identical(model_tensors(dir + "/whole.pt"), model_tensors(dir + "/parts.pt")));
}

// The run the checkpoint crash test interrupts.
TrainSettings crash_settings() {
  TrainSettings s = quick(Arch::kBel, 3);
  s.min_epochs = 0;
  s.patience = 10;
  return s;
}

// Run as a child by the test below: resumes the run in ARG and is killed
// after the next checkpoint's temporary file is written and fsynced (and
// its checksum file renamed), before the checkpoint's rename.
TEST_F(Trainer, CrashChildWritesTheNextCheckpoint) {
  const std::string dir = crash_test::child_arg();
  if (dir.empty()) GTEST_SKIP() << "run as a child by AKillBeforeTheCheckpointsRename...";
  crash_test::pause_before_rename_of("/ckpt/checkpoint.pt");
  train(crash_settings(), {&own}, dir + "/m.pt", dir + "/ckpt");
  FAIL() << "the checkpoint was not paused before its rename";
}

TEST_F(Trainer, AKillBeforeTheCheckpointsRenameLeavesTheOldOneIntactAndResumable) {
  const std::string dir = scratch("crash_ckpt");
  std::atomic<bool> stop{false};
  train(crash_settings(), {&own}, dir + "/m.pt", dir + "/ckpt",
        hooks(
            [&](const EpochReport& r) {
              if (r.epoch == 1) stop = true;
            },
            &stop));
  const std::string ckpt = dir + "/ckpt/checkpoint.pt";
  const std::string before = test::slurp(ckpt);
  ASSERT_FALSE(before.empty());
  ASSERT_TRUE(crash_test::run_child_and_kill_before_rename(
      "Trainer.CrashChildWritesTheNextCheckpoint", dir, dir + ".log"))
      << "see " << dir << ".log";
  EXPECT_TRUE(test::slurp(ckpt) == before) << "the checkpoint changed";  // not printed: megabytes
  // The child got as far as a whole temporary checkpoint (left behind).
  int temporaries = 0;
  for (const auto& e : fs::directory_iterator(dir + "/ckpt"))
    temporaries += e.path().filename().string().rfind("checkpoint.pt.tmp", 0) == 0;
  EXPECT_EQ(temporaries, 1);
  // The checksum file, renamed before the checkpoint, keeps the old one's
  // checksum: the old checkpoint is resumed, not thrown away.
  const nlohmann::json again = train(crash_settings(), {&own}, dir + "/m.pt", dir + "/ckpt");
  EXPECT_EQ(again["resumed_from_epoch"], 1);
  EXPECT_EQ(again["epochs_run"], 3);
  // The killed child's temporary file (its pid is gone) went when the
  // checkpoint folder was opened again.
  temporaries = 0;
  for (const auto& e : fs::directory_iterator(dir + "/ckpt"))
    temporaries += e.path().filename().string().rfind("checkpoint.pt.tmp", 0) == 0;
  EXPECT_EQ(temporaries, 0);
}

TEST_F(Trainer, CheckpointOfOtherSettingsIsRefused) {
  const std::string dir = scratch("other_ckpt");
  train(quick(Arch::kNobel, 1), {&own}, dir + "/a.pt", dir + "/ckpt");
  TrainSettings s = quick(Arch::kNobel, 1);
  s.lr = 0.0005;
  EXPECT_THROW(train(s, {&own}, dir + "/b.pt", dir + "/ckpt"), InputError);
}

TEST(BeliefMask, OtherAgentSamplesGiveNoBeliefLossAndNoBeliefGradient) {
  torch::manual_seed(5);
  SpsNet net(SpsOptions(7, 7).beliefs(true));
  const auto weights = penalised_weights(net);
  Batch b;
  b.x = torch::randn({6, 20, 7, 7});
  b.target = torch::randint(0, 49, {6}, torch::kInt64);
  b.action = torch::randint(0, 9, {6}, torch::kInt64);
  b.position = torch::randint(0, 49, {6}, torch::kInt64);
  b.belief = torch::softmax(torch::randn({6, 49}), 1);
  b.belief_mask = torch::zeros({6});
  LossTerms none = compute_loss(net->forward(b.x), b, weights, 0, 0, RegReduction::kSum);
  EXPECT_EQ(none.belief.item<double>(), 0.0);
  net->zero_grad();
  none.total.backward();
  EXPECT_EQ(net->belief->fc->weight.grad().abs().sum().item<double>(), 0.0);
  EXPECT_GT(net->target->fc->weight.grad().abs().sum().item<double>(), 0.0);

  // Half the samples known: the loss is the mean KL over exactly those.
  b.belief_mask = torch::tensor({1.f, 0.f, 1.f, 0.f, 0.f, 0.f});
  const SpsOutput o = net->forward(b.x);
  const LossTerms half = compute_loss(o, b, weights, 0, 0, RegReduction::kSum);
  const torch::Tensor kl = belief_kl(o.belief, b.belief);
  EXPECT_NEAR(half.belief.item<double>(), (kl[0] + kl[2]).item<double>() / 2, 1e-5);
  EXPECT_GT(half.belief.item<double>(), 0.0);
  net->zero_grad();
  half.total.backward();
  EXPECT_GT(net->belief->fc->weight.grad().abs().sum().item<double>(), 0.0);
}

TEST(BeliefMask, KlIsZeroWhenTheHeadMatchesTheBeliefAndIgnoresRuledOutCells) {
  const torch::Tensor p = torch::tensor({{0.5f, 0.5f, 0.f}});
  const torch::Tensor logits = torch::tensor({{0.f, 0.f, -1000.f}});
  EXPECT_NEAR(belief_kl(logits, p).item<double>(), 0.0, 1e-6);
}

TEST(Regulariser, ReductionsNormaliseAsNamed) {
  torch::manual_seed(1);
  SpsNet net(SpsOptions(7, 7).beliefs(false));
  const auto w = penalised_weights(net);
  double abs_sum = 0, n = 0, layer_mean = 0;
  for (const auto& t : w) {
    abs_sum += t.abs().sum().item<double>();
    layer_mean += t.abs().mean().item<double>();
    n += static_cast<double>(t.numel());
  }
  Batch b;
  b.x = torch::randn({2, 20, 7, 7});
  b.target = torch::zeros({2}, torch::kInt64);
  b.action = torch::zeros({2}, torch::kInt64);
  b.position = torch::zeros({2}, torch::kInt64);
  b.belief = torch::zeros({2, 49});
  b.belief_mask = torch::zeros({2});
  const SpsOutput o = net->forward(b.x);
  EXPECT_NEAR(compute_loss(o, b, w, 0.5, 0, RegReduction::kSum).l1.item<double>(), 0.5 * abs_sum,
              1e-2);
  EXPECT_NEAR(compute_loss(o, b, w, 0.5, 0, RegReduction::kMean).l1.item<double>(),
              0.5 * abs_sum / n, 1e-6);
  EXPECT_NEAR(compute_loss(o, b, w, 0.5, 0, RegReduction::kLayerMean).l1.item<double>(),
              0.5 * layer_mean, 1e-5);
  // Biases are not penalised; batch-norm scales are (as in the reference).
  for (const auto& t : w) EXPECT_NE(t.dim(), 0);
  EXPECT_EQ(w.size(),
            2u * 1 + 4u * 2 + 2u * 5 + 3u);  // stem+bn, 2 blocks, 2 map heads, action head
}

TEST(Regulariser, TheActionHeadCanBeLeftOutOfThePenaltyAndNothingElse) {
  torch::manual_seed(1);
  SpsNet net(SpsOptions(7, 7).beliefs(true));
  const auto all = penalised_weights(net);
  const auto without = penalised_weights(net, false);
  // The action head's conv and two linear layers: their weights only.
  ASSERT_EQ(all.size(), without.size() + 3);
  const std::vector<torch::Tensor> action = {net->action->conv->weight, net->action->fc1->weight,
                                             net->action->fc2->weight};
  for (const auto& a : action) {
    EXPECT_TRUE(std::any_of(all.begin(), all.end(), [&](const auto& t) { return t.is_same(a); }));
    EXPECT_FALSE(
        std::any_of(without.begin(), without.end(), [&](const auto& t) { return t.is_same(a); }));
  }
  // Penalising the rest gives the action head no penalty gradient.
  for (const auto& p : net->parameters()) p.mutable_grad() = torch::zeros_like(p);
  add_penalty_grad(without, 5e-3, 1e-3, RegReduction::kSum);
  for (const auto& a : action) EXPECT_EQ(a.grad().abs().sum().item<double>(), 0.0);
  EXPECT_GT(net->target->fc->weight.grad().abs().sum().item<double>(), 0.0);
  EXPECT_GT(net->stem->weight.grad().abs().sum().item<double>(), 0.0);
}

TEST(Regulariser, AnalyticPenaltyGradientEqualsAutograd) {
  for (RegReduction red : {RegReduction::kSum, RegReduction::kMean, RegReduction::kLayerMean}) {
    torch::manual_seed(2);
    SpsNet net(SpsOptions(7, 7).beliefs(true));
    const auto w = penalised_weights(net);
    Batch b;
    b.x = torch::randn({3, 20, 7, 7});
    b.target = torch::randint(0, 49, {3}, torch::kInt64);
    b.action = torch::randint(0, 9, {3}, torch::kInt64);
    b.position = torch::randint(0, 49, {3}, torch::kInt64);
    b.belief = torch::softmax(torch::randn({3, 49}), 1);
    b.belief_mask = torch::ones({3});
    net->eval();  // same forward twice (no batch-norm statistics update)
    net->zero_grad();
    compute_loss(net->forward(b.x), b, w, 0.05, 0.01, red, true).total.backward();
    std::vector<torch::Tensor> autograd;
    for (const auto& p : net->parameters()) autograd.push_back(p.grad().clone());
    net->zero_grad();
    const LossTerms lt = compute_loss(net->forward(b.x), b, w, 0.05, 0.01, red, false);
    lt.total.backward();
    add_penalty_grad(w, 0.05, 0.01, red);
    const auto params = net->parameters();
    for (size_t i = 0; i < params.size(); ++i) {
      EXPECT_TRUE(torch::allclose(params[i].grad(), autograd[i], 1e-4, 1e-6))
          << reduction_name(red) << " parameter " << i;
    }
    EXPECT_GT(lt.l1.item<double>(), 0.0);
  }
}

TEST_F(Trainer, AModelThatCannotBeWrittenAfterTrainingIsAnIoErrorNotBadInput) {
  const std::string dir = scratch("unwritable_model");
  const std::string out = dir + "/m.pt";
  fs::create_directories(out + "/occupied");  // a folder where the model file goes
  EXPECT_THROW(train(quick(Arch::kNobel, 1), {&own}, out), IoError);
}

TEST_F(Trainer, BadInputIsRefusedWithAnInputError) {
  const std::string dir = scratch("bad");
  auto message = [&](const TrainSettings& s, const std::vector<const sim::Dataset*>& d,
                     const std::string& out) {
    try {
      train(s, d, out);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  EXPECT_NE(message(quick(Arch::kBel, 1), {&other}, dir + "/x.pt").find("beliefs"),
            std::string::npos);
  TrainSettings s = quick(Arch::kNobel, 1);
  s.lr = 0;
  EXPECT_NE(message(s, {&own}, dir + "/x.pt").find("lr"), std::string::npos);
  s = quick(Arch::kNobel, 1);
  s.batch = 0;
  EXPECT_NE(message(s, {&own}, dir + "/x.pt").find("batch"), std::string::npos);
  EXPECT_NE(
      message(quick(Arch::kNobel, 1), {&own}, "/nonexistent-dir/x.pt").find("cannot be written"),
      std::string::npos);
  EXPECT_NE(message(quick(Arch::kNobel, 1), {}, dir + "/x.pt").find("no dataset"),
            std::string::npos);
  s = quick(Arch::kNobel, 1);
  s.validation_maps = 4;
  EXPECT_NE(message(s, {&own}, dir + "/x.pt").find("validation"), std::string::npos);
  EXPECT_THROW(parse_arch("resnet"), InputError);
  // nobel trains on other-agent data alone.
  EXPECT_EQ(message(quick(Arch::kNobel, 1), {&other}, dir + "/x.pt"), "(no error)");
}

TEST_F(Trainer, EvaluateReportsEveryConditionWithSamplesAndSkips) {
  const std::string dir = scratch("eval");
  train(quick(Arch::kBel, 1), {&own}, dir + "/m.pt");
  sim::Dataset test = testing::make_dataset(3, 6, 303);
  sim::Dataset weak = testing::make_dataset(3, 4, 404, true, 7, 25);
  const nlohmann::json m = evaluate(dir + "/m.pt", {&test, &weak}, {"all"}, 9);
  const std::vector<std::string> names = all_conditions({&test, &weak});
  EXPECT_EQ(names.size(), 3u + 18u + 2u);
  ASSERT_EQ(m["conditions"].size(), names.size());
  int global_samples = 0;
  // Every step, plus t = T of the trajectories that reached the target.
  for (const auto& t : test.trajectories) global_samples += t.steps() + (t.reached ? 1 : 0);
  for (const std::string& n : names) {
    const auto& c = m["conditions"][n];
    ASSERT_TRUE(c.contains("samples") && c.contains("skipped") && c.contains("target_accuracy"))
        << n;
    if (c["samples"].get<int>() > 0) {
      EXPECT_GE(c["target_accuracy"].get<double>(), 0.0);
      EXPECT_LE(c["target_accuracy"].get<double>(), 1.0);
    }
  }
  // global uses only the training actor's trajectories (250 simulations).
  EXPECT_EQ(m["conditions"]["global"]["samples"].get<int>(), global_samples);
  EXPECT_EQ(m["conditions"]["global"]["skipped"].get<int>(), 0);
  EXPECT_EQ(m["conditions"]["agent-250"]["samples"].get<int>(), global_samples);
  int weak_samples = 0;
  for (const auto& t : weak.trajectories) weak_samples += t.steps() + (t.reached ? 1 : 0);
  EXPECT_EQ(m["conditions"]["agent-25"]["samples"].get<int>(), weak_samples);
  // The seen and unseen halves of a condition partition its population.
  for (const char* kind : {"neglected-1", "aligned-2"}) {
    const auto& seen = m["conditions"][std::string(kind) + "-seen"];
    const auto& unseen = m["conditions"][std::string(kind) + "-unseen"];
    EXPECT_EQ(seen["samples"].get<int>() + seen["skipped"].get<int>() +
                  unseen["samples"].get<int>() + unseen["skipped"].get<int>(),
              global_samples)
        << kind;
  }
  EXPECT_GT(m["conditions"]["aligned-3-seen"]["skipped"].get<int>(), 0);
  EXPECT_TRUE(m["belief_kl"].is_number());
  EXPECT_TRUE(m["next_action_accuracy"].is_number());
  EXPECT_EQ(m["seed"], 9);
  // Same seed, same numbers.
  EXPECT_EQ(evaluate(dir + "/m.pt", {&test, &weak}, {"all"}, 9)["conditions"], m["conditions"]);
  // The bound next to each accuracy is observer_bound's, on the same placement.
  const nlohmann::json b =
      observer_bound({&test, &weak}, {"all"}, {}, quick(Arch::kBel, 1), 9, 250);
  for (const std::string& n : names) {
    const auto& e = m["conditions"][n];
    const auto& f = b["conditions"][n];
    EXPECT_EQ(e["samples"], f["samples"]) << n;
    EXPECT_EQ(e["bound"], f["bound"]) << n;
    EXPECT_EQ(e["bound_history"], f["bound_history"]) << n;
    EXPECT_EQ(e["bound_agnostic"], f["bound_agnostic"]) << n;
    EXPECT_EQ(e["ceiling"], f["ceiling"]) << n;
    EXPECT_EQ(e["motion"], f["motion"]) << n;
    ASSERT_EQ(e["phases"].size(), 4u) << n;
    for (auto p = e["phases"].begin(); p != e["phases"].end(); ++p) {
      EXPECT_EQ(p.value()["bound"], f["phases"][p.key()]["bound"]) << n << " " << p.key();
    }
  }
  const nlohmann::json one = evaluate(dir + "/m.pt", {&test}, {"global"}, 9, 1, {"final"});
  ASSERT_EQ(one["conditions"]["global"]["phases"].size(), 1u);
  EXPECT_EQ(one["conditions"]["global"]["phases"]["final"]["target_accuracy"].is_number(),
            one["conditions"]["global"]["phases"]["final"]["samples"].get<int>() > 0);
  EXPECT_THROW(evaluate(dir + "/m.pt", {&test}, {"global"}, 9, 1, {"finale"}), InputError);
}

TEST_F(Trainer, ACancelBeforeTrainingOrDuringEvaluationReturnsAtOnceMarkedCancelled) {
  // A worker told to stop must not first finish the setup or the whole
  // evaluation (CI: a SIGTERM there hit the stop watchdog, 2026-12-24).
  const std::string dir = scratch("cancel_early");
  std::atomic<bool> stop{true};
  const nlohmann::json run =
      train(quick(Arch::kBel, 1), {&own}, dir + "/never.pt", "", hooks(nullptr, &stop));
  EXPECT_TRUE(run["cancelled"].get<bool>());
  EXPECT_FALSE(fs::exists(dir + "/never.pt"));
  train(quick(Arch::kBel, 1), {&own}, dir + "/m.pt");
  sim::Dataset test = testing::make_dataset(3, 6, 303);
  const nlohmann::json m =
      evaluate(dir + "/m.pt", {&test}, {"all"}, 9, 1, {}, nlohmann::json::object(), false, &stop);
  EXPECT_TRUE(m["cancelled"].get<bool>());
  EXPECT_TRUE(m["conditions"].empty());
  stop = false;
  const nlohmann::json whole =
      evaluate(dir + "/m.pt", {&test}, {"all"}, 9, 1, {}, nlohmann::json::object(), false, &stop);
  EXPECT_FALSE(whole.contains("cancelled"));
  EXPECT_EQ(whole, evaluate(dir + "/m.pt", {&test}, {"all"}, 9));
}

TEST_F(Trainer, EvaluateRefusesAMissingOrCorruptModelAndUnknownConditions) {
  const std::string dir = scratch("eval_bad");
  sim::Dataset test = testing::make_dataset(2, 3, 505);
  EXPECT_THROW(evaluate(dir + "/missing.pt", {&test}, {"all"}, 1), InputError);
  std::ofstream(dir + "/junk.pt") << "not a model";
  EXPECT_THROW(evaluate(dir + "/junk.pt", {&test}, {"all"}, 1), InputError);
  train(quick(Arch::kNobel, 1), {&own}, dir + "/m.pt");
  EXPECT_THROW(evaluate(dir + "/m.pt", {&test}, {"neglected-9-seen"}, 1), InputError);
  const nlohmann::json m = evaluate(dir + "/m.pt", {&test}, {"hidden"}, 1);
  EXPECT_EQ(m["conditions"].size(), 1u);
  EXPECT_TRUE(m["belief_kl"].is_null());
  EXPECT_TRUE(m["next_action_accuracy"].is_number());
}

// The rule for every model a job or `eval` reads: its bytes match the
// checksum train wrote beside it (MODEL.sum), or the caller says unchecked.
TEST_F(Trainer, EvaluateUsesAModelOnlyWithItsMatchingChecksumOrWhenToldUnchecked) {
  const std::string dir = scratch("eval_sum");
  sim::Dataset test = testing::make_dataset(2, 3, 505);
  const std::string model = dir + "/m.pt";
  train(quick(Arch::kNobel, 1), {&own}, model);
  ASSERT_TRUE(fs::exists(model_sum_path(model)));
  EXPECT_NO_THROW(evaluate(model, {&test}, {"hidden"}, 1));
  auto refusal = [&](bool unchecked) {
    try {
      evaluate(model, {&test}, {"hidden"}, 1, 1, {}, nlohmann::json::object(), unchecked);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  const std::string bytes = test::slurp(model);
  std::string flipped = bytes;
  flipped[bytes.size() / 2] = static_cast<char>(flipped[bytes.size() / 2] ^ 0x01);  // one bit
  std::ofstream(model, std::ios::binary | std::ios::trunc) << flipped;
  EXPECT_EQ(refusal(false).rfind("model '" + model + "' is damaged: its hash is ", 0), 0u)
      << refusal(false);
  std::ofstream(model, std::ios::binary | std::ios::trunc) << bytes;
  EXPECT_EQ(refusal(false), "(accepted)");
  fs::remove(model_sum_path(model));
  EXPECT_EQ(refusal(false).rfind("model '" + model + "' has no checksum beside it", 0), 0u)
      << refusal(false);
  EXPECT_EQ(refusal(true), "(accepted)");
}

}  // namespace
}  // namespace tom::sps
