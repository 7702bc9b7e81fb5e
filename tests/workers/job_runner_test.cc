// Tests of the job bodies (workers/nodes/job_runner.h) with a fake context: no DDS,
// no worker process, tiny planner settings so each test takes well under a
// second.
#include "workers/nodes/job_runner.h"

#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "coordinator/campaign/job.h"
#include "sim/base/error.h"
#include "sim/dataset.h"
#include "tests/workers/e2e_util.h"
#include "workers/nodes/dataset_cache.h"

namespace tom::workers {
namespace {

using nlohmann::json;

// Records what a job body does; datasets it awaits come from `files`.
class FakeContext : public JobContext {
 public:
  void report(const std::function<void(protocol::Progress&)>& edit) override {
    edit(latest);
    reports.push_back(latest);
    if (on_report) on_report(latest);
  }
  const std::atomic<bool>& cancel() const override { return cancelled; }
  void publish_dataset(const std::string& id, const std::vector<uint8_t>& bytes,
                       const std::string& hash) override {
    published[id] = bytes;
    hashes[id] = hash;
  }
  std::optional<std::vector<uint8_t>> await_dataset(const std::string& id, const std::string& hash,
                                                    double timeout_s) override {
    awaited_timeout = timeout_s;
    awaited_hashes[id] = hash;
    const auto it = files.find(id);
    if (it == files.end() || cancelled) return std::nullopt;
    const std::string text = e2e::slurp(it->second);
    return std::vector<uint8_t>(text.begin(), text.end());
  }
  void warn(const std::string& message) override { warnings.push_back(message); }

  // How many reports carried `message`.
  int reports_saying(const std::string& message) const {
    int n = 0;
    for (const auto& p : reports) n += p.message == message;
    return n;
  }

  std::atomic<bool> cancelled{false};
  std::function<void(const protocol::Progress&)> on_report;  // e.g. cancel midway
  protocol::Progress latest;
  std::vector<protocol::Progress> reports;
  std::map<std::string, std::vector<uint8_t>> published;
  std::map<std::string, std::string> hashes;
  std::map<std::string, std::string> files;           // dataset id -> file
  std::map<std::string, std::string> awaited_hashes;  // dataset id -> committed hash asked for
  std::vector<std::string> warnings;
  double awaited_timeout = -1;
};

protocol::Job job(const std::string& id, protocol::JobKind kind, const json& descriptor) {
  protocol::Job j;
  j.job_id = id;
  j.campaign_id = "c1";
  j.kind = kind;
  j.descriptor_json = descriptor.dump();
  j.state = protocol::JobState::kAssigned;
  j.attempt = 1;
  j.worker_id = "w1";
  // The committed hash of every input, as the coordinator's assignment
  // carries it ("h-" + id here: the fake context does not check it).
  json inputs = json::object();
  if (descriptor.contains("train_dataset"))
    inputs[descriptor["train_dataset"].get<std::string>()] =
        "h-" + descriptor["train_dataset"].get<std::string>();
  for (const auto& t : descriptor.value("test_datasets", json::array()))
    inputs[t.get<std::string>()] = "h-" + t.get<std::string>();
  j.inputs_json = inputs.dump();
  return j;
}

// One small map, two trajectories with a shallow search: a few milliseconds.
coord::PlanJob tiny_plan(const std::string& split = "train") {
  coord::PlanJob p;
  p.split = split;
  p.maps = 1;
  p.seed = 7;
  p.simulations = 8;
  p.trajectories = 2;
  p.planner = {{"map", json::object()}, {"view", json::object()}};
  return p;
}

coord::BoundJob bound_over(const std::string& dataset, std::vector<uint64_t> seeds) {
  coord::BoundJob b;
  b.test_datasets = {dataset};
  b.seeds = std::move(seeds);
  b.conditions = {"all"};
  return b;
}

// Runs a tiny test-split planner job and makes its dataset available to `ctx`
// as dataset `id`.
void provide_dataset(FakeContext& ctx, const std::string& id, const RunnerOptions& o) {
  FakeContext maker;
  run_job(job(id, protocol::JobKind::kPlan, coord::to_json(tiny_plan("test"))), o, maker);
  const std::string path = o.cache_dir + "/" + id + ".tsd";
  sim::write_dataset(
      sim::decode_dataset(maker.published.at(id).data(), maker.published.at(id).size(), id), path);
  ctx.files[id] = path;
}

RunnerOptions options(const std::string& name) {
  return RunnerOptions{e2e::fresh_dir("job_runner_" + name), 7};
}

TEST(JobRunner, APlannerJobPublishesItsDatasetAndReportsItsEpisodes) {
  FakeContext ctx;
  const JobOutput out = run_job(job("p1", protocol::JobKind::kPlan, coord::to_json(tiny_plan())),
                                options("plan"), ctx);

  EXPECT_EQ(out.dataset_id, "p1");
  ASSERT_EQ(ctx.published.count("p1"), 1u);
  const std::vector<uint8_t>& bytes = ctx.published["p1"];
  EXPECT_EQ(ctx.hashes["p1"], content_hash(bytes));
  const sim::Dataset d = sim::decode_dataset(bytes.data(), bytes.size(), "published");
  EXPECT_EQ(d.trajectories.size(), 2u);

  const coord::PlanResult r = coord::plan_result(json::parse(out.payload_json));
  EXPECT_EQ(r.dataset_id, "p1");
  EXPECT_EQ(r.content_hash, ctx.hashes["p1"]);
  EXPECT_EQ(r.bytes, bytes.size());
  EXPECT_EQ(r.trajectories, 2);

  ASSERT_FALSE(ctx.reports.empty());
  EXPECT_EQ(ctx.latest.message, "episodes");
  EXPECT_EQ(ctx.latest.step, 2u);
  EXPECT_EQ(ctx.latest.total_steps, 2u);
}

TEST(JobRunner, ABoundJobComputesOneBoundPerSeedFromTheAwaitedDataset) {
  const RunnerOptions o = options("bound");
  FakeContext ctx;
  provide_dataset(ctx, "t1", o);
  const JobOutput out = run_job(
      job("b1", protocol::JobKind::kPlan, coord::to_json(bound_over("t1", {1, 2}))), o, ctx);

  EXPECT_TRUE(out.dataset_id.empty());
  EXPECT_EQ(json::parse(out.payload_json).at("bounds").size(), 2u);
  EXPECT_EQ(ctx.reports_saying("waiting for dataset t1"), 1);
  EXPECT_EQ(ctx.reports_saying("bound"), 2);
  EXPECT_DOUBLE_EQ(ctx.awaited_timeout, 7);
  EXPECT_TRUE(ctx.published.empty());
}

TEST(JobRunner, CancellingABoundJobStopsItBeforeTheNextSeed) {
  const RunnerOptions o = options("bound_cancel");
  FakeContext ctx;
  provide_dataset(ctx, "t1", o);
  ctx.on_report = [&](const protocol::Progress& p) {
    if (p.message == "bound") ctx.cancelled = true;
  };
  EXPECT_THROW(
      run_job(job("b1", protocol::JobKind::kPlan, coord::to_json(bound_over("t1", {1, 2, 3}))), o,
              ctx),
      JobCancelled);
  EXPECT_EQ(ctx.reports_saying("bound"), 1);
}

TEST(JobRunner, ATrainerCancelledWhileWaitingForItsDatasetStopsWithoutTraining) {
  coord::TrainJob t;
  t.train_dataset = "never";
  FakeContext ctx;
  ctx.cancelled = true;
  EXPECT_THROW(
      run_job(job("t1", protocol::JobKind::kTrain, coord::to_json(t)), options("cancel"), ctx),
      JobCancelled);
  EXPECT_EQ(ctx.reports_saying("waiting for dataset never"), 1);
  EXPECT_EQ(ctx.reports_saying("training"), 0);
}

TEST(JobRunner, ADatasetThatNeverArrivesFailsTheJobNamingItAndTheWait) {
  coord::TrainJob t;
  t.train_dataset = "lost";
  FakeContext ctx;
  try {
    run_job(job("t1", protocol::JobKind::kTrain, coord::to_json(t)), options("lost"), ctx);
    FAIL() << "no error";
  } catch (const JobCancelled&) {
    FAIL() << "not cancelled";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()), "dataset lost did not arrive within 7 s");
  }
}

TEST(JobRunner, AnInputIsAwaitedByTheHashItsAssignmentCarriesAndNeverWithoutOne) {
  coord::TrainJob t;
  t.train_dataset = "d1";
  FakeContext ctx;
  ctx.cancelled = true;
  EXPECT_THROW(
      run_job(job("t1", protocol::JobKind::kTrain, coord::to_json(t)), options("hash"), ctx),
      JobCancelled);
  EXPECT_EQ(ctx.awaited_hashes.at("d1"), "h-d1");

  // An assignment without the committed hash: refused before any wait.
  FakeContext bare;
  protocol::Job j = job("t1", protocol::JobKind::kTrain, coord::to_json(t));
  j.inputs_json = "";
  try {
    run_job(j, options("nohash"), bare);
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()),
              "job t1 carries no committed content hash for its input dataset d1");
  }
  EXPECT_TRUE(bare.awaited_hashes.empty());
}

TEST(JobRunner, ACancelledPlannerFinishesItsEpisodesButReturnsNoResult) {
  FakeContext ctx;
  ctx.cancelled = true;
  EXPECT_THROW(run_job(job("p1", protocol::JobKind::kPlan, coord::to_json(tiny_plan())),
                       options("plan_cancel"), ctx),
               JobCancelled);
  EXPECT_EQ(ctx.latest.message, "episodes");
}

// A trainer's checkpoint in the cache is resumed only if it is this job's
// and intact: one of another job's settings, or with a byte changed, is
// discarded (logged, or said on stderr), and training starts over.
TEST(JobRunner, AForeignOrDamagedCheckpointInTheCacheIsDiscardedAndTrainingStartsOver) {
  const RunnerOptions o = options("foreign_ckpt");
  FakeContext ctx;
  {
    FakeContext maker;
    coord::PlanJob p = tiny_plan("train");
    p.maps = 3;
    run_job(job("d1", protocol::JobKind::kPlan, coord::to_json(p)), o, maker);
    const std::string path = o.cache_dir + "/d1.tsd";
    sim::write_dataset(
        sim::decode_dataset(maker.published.at("d1").data(), maker.published.at("d1").size(), "d1"),
        path);
    ctx.files["d1"] = path;
  }
  provide_dataset(ctx, "t1", o);
  auto trainer = [](double lr) {
    coord::TrainJob t;
    t.arch = "nobel";
    t.lr = lr;
    t.maps = 3;
    t.train_dataset = "d1";
    t.test_datasets = {"t1"};
    t.training = {{"max_epochs", 1}, {"min_epochs", 0}, {"validation_maps", 1}};
    return coord::to_json(t);
  };
  auto resumed_from = [](const JobOutput& out) {
    return json::parse(out.payload_json).at("train").at("resumed_from_epoch").get<int>();
  };
  const JobOutput first = run_job(job("a", protocol::JobKind::kTrain, trainer(0.001)), o, ctx);
  EXPECT_EQ(resumed_from(first), 0);
  const std::string ckpt = o.cache_dir + "/checkpoints/a";
  ASSERT_TRUE(std::filesystem::exists(ckpt + "/checkpoint.pt"));
  // Its own intact checkpoint: resumed (1 epoch of 1: nothing left to train).
  EXPECT_EQ(resumed_from(run_job(job("a", protocol::JobKind::kTrain, trainer(0.001)), o, ctx)), 1);
  // Another job's (other settings) in this job's place: discarded.
  std::filesystem::copy(ckpt, o.cache_dir + "/checkpoints/b");
  const JobOutput foreign = run_job(job("b", protocol::JobKind::kTrain, trainer(0.002)), o, ctx);
  EXPECT_EQ(resumed_from(foreign), 0);
  ASSERT_FALSE(ctx.warnings.empty());
  EXPECT_NE(ctx.warnings.back().find("job b: discarding checkpoint"), std::string::npos)
      << ctx.warnings.back();
  EXPECT_NE(ctx.warnings.back().find("other settings"), std::string::npos) << ctx.warnings.back();
  // Its own, with one byte changed: not resumed.
  {
    const std::string file = ckpt + "/checkpoint.pt";
    const auto at = static_cast<std::streamoff>(std::filesystem::file_size(file) / 2);
    std::fstream f(file, std::ios::in | std::ios::out | std::ios::binary);
    f.seekg(at);
    const char was = static_cast<char>(f.get());
    f.seekp(at);
    f.put(static_cast<char>(was ^ 0x5a));
  }
  EXPECT_EQ(resumed_from(run_job(job("a", protocol::JobKind::kTrain, trainer(0.001)), o, ctx)), 0);
}

// The InputError message of run_job for `descriptor` ("" if none).
std::string input_error(protocol::JobKind kind, const std::string& descriptor) {
  protocol::Job j = job("x1", kind, json::object());
  j.descriptor_json = descriptor;
  FakeContext ctx;
  try {
    run_job(j, options("bad"), ctx);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(JobRunner, ABadDescriptorIsAnInputErrorThatSaysWhatIsWrong) {
  EXPECT_NE(input_error(protocol::JobKind::kPlan, "{not json").find("x1: descriptor is not JSON"),
            std::string::npos);
  EXPECT_NE(input_error(protocol::JobKind::kPlan, "[1, 2]").find("x1: descriptor is not an object"),
            std::string::npos);
  json plan = coord::to_json(tiny_plan());
  plan["maps"] = 0;
  EXPECT_NE(input_error(protocol::JobKind::kPlan, plan.dump()).find("maps"), std::string::npos)
      << input_error(protocol::JobKind::kPlan, plan.dump());
  json train = coord::to_json(coord::TrainJob{});
  train["arch"] = "mlp";
  EXPECT_NE(input_error(protocol::JobKind::kTrain, train.dump()).find("arch"), std::string::npos);
  EXPECT_NE(input_error(protocol::JobKind::kTrain, coord::to_json(tiny_plan()).dump()).find("kind"),
            std::string::npos)
      << "a planner descriptor on a trainer job";
}

}  // namespace
}  // namespace tom::workers
