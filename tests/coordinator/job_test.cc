#include "coordinator/campaign/job.h"

#include <functional>

#include <gtest/gtest.h>

#include "sim/base/error.h"

namespace tom::coord {
namespace {

using nlohmann::json;

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no InputError)";
}

PlanJob plan() {
  PlanJob p;
  p.split = "test";
  p.maps = 10;
  p.seed = 18446744073709551557ULL;  // above INT64_MAX: seeds are full 64-bit
  p.simulations = 250;
  p.trajectories = 30;
  p.planner = {{"depth", 7}, {"map", {{"width", 9}}}, {"view", {{"radius", 2}}}};
  return p;
}

TrainJob train() {
  TrainJob t;
  t.arch = "nobel";
  t.lr = 0.0005;
  t.seed = 3;
  t.maps = 25;
  t.train_dataset = "aaaaaaaaaaaaaaaa";
  t.test_datasets = {"bbbbbbbbbbbbbbbb", "cccccccccccccccc"};
  t.training = {{"max_epochs", 4}};
  t.axes = {{"min_history", 2}, {"rollout", "random"}};
  return t;
}

BoundJob bound() {
  BoundJob b;
  b.test_datasets = {"bbbbbbbbbbbbbbbb"};
  b.train_simulations = 250;
  b.window = 3;
  b.include_final = false;
  b.distractors = "avoid-visited";
  b.min_history = 1;
  b.seeds = {1, 2};
  b.conditions = {"global", "hidden"};
  b.map_set = 2;
  b.point = {{"detection", 0.5}};
  return b;
}

PlanResult plan_res() {
  return PlanResult{"aaaaaaaaaaaaaaaa", "0123456789abcdef", 4096, 30, 612, 20.4, 0.9};
}

TEST(Job, APlanJobRoundTripsEveryField) {
  const PlanJob p = plan();
  const PlanJob q = plan_job(to_json(p));
  EXPECT_EQ(q.split, p.split);
  EXPECT_EQ(q.maps, p.maps);
  EXPECT_EQ(q.seed, p.seed);
  EXPECT_EQ(q.simulations, p.simulations);
  EXPECT_EQ(q.trajectories, p.trajectories);
  EXPECT_EQ(q.planner, p.planner);
  EXPECT_EQ(to_json(q), to_json(p));
}

TEST(Job, ATrainJobRoundTripsEveryFieldWithItsAxesAtTheTopLevel) {
  const TrainJob t = train();
  const json j = to_json(t);
  EXPECT_EQ(j.at("min_history"), 2);  // the documented place of an extra axis
  const TrainJob u = train_job(j);
  EXPECT_EQ(u.arch, t.arch);
  EXPECT_EQ(u.lr, t.lr);
  EXPECT_EQ(u.seed, t.seed);
  EXPECT_EQ(u.maps, t.maps);
  EXPECT_EQ(u.train_dataset, t.train_dataset);
  EXPECT_EQ(u.test_datasets, t.test_datasets);
  EXPECT_EQ(u.training, t.training);
  EXPECT_EQ(u.axes, t.axes);
  EXPECT_EQ(to_json(u), j);
}

TEST(Job, ABoundJobRoundTripsEveryField) {
  const BoundJob b = bound();
  const BoundJob c = bound_job(to_json(b));
  EXPECT_EQ(c.test_datasets, b.test_datasets);
  EXPECT_EQ(c.train_simulations, b.train_simulations);
  EXPECT_EQ(c.window, b.window);
  EXPECT_EQ(c.include_final, b.include_final);
  EXPECT_EQ(c.distractors, b.distractors);
  EXPECT_EQ(c.min_history, b.min_history);
  EXPECT_EQ(c.seeds, b.seeds);
  EXPECT_EQ(c.conditions, b.conditions);
  EXPECT_EQ(c.map_set, b.map_set);
  EXPECT_EQ(c.point, b.point);
  EXPECT_EQ(to_json(c), to_json(b));
}

TEST(Job, ResultPayloadsRoundTripEveryField) {
  const PlanResult p = plan_res();
  const PlanResult q = plan_result(to_json(p));
  EXPECT_EQ(q.dataset_id, p.dataset_id);
  EXPECT_EQ(q.content_hash, p.content_hash);
  EXPECT_EQ(q.bytes, p.bytes);
  EXPECT_EQ(q.trajectories, p.trajectories);
  EXPECT_EQ(q.samples, p.samples);
  EXPECT_EQ(q.mean_steps, p.mean_steps);
  EXPECT_EQ(q.reach_rate, p.reach_rate);
  const TrainResult t{{{"epochs_run", 3}}, {{"conditions", json::object()}}};
  const TrainResult u = train_result(to_json(t));
  EXPECT_EQ(u.run, t.run);
  EXPECT_EQ(u.metrics, t.metrics);
}

TEST(Job, VersionOneWritesNoVersionKeySoJobIdsOfOldLedgersStayValid) {
  for (const json& j : {to_json(plan()), to_json(train()), to_json(bound()), to_json(plan_res())})
    EXPECT_FALSE(j.contains("version")) << j.dump();
  json d = to_json(train());
  d["version"] = 1;
  EXPECT_EQ(train_job(d).axes, train().axes);  // "version" is not an axis
  d["version"] = 2;
  EXPECT_EQ(error_of([&] { train_job(d); }),
            "descriptor.version: version 2 is newer than this build reads (1)");
}

// Each case breaks one field of a valid document and names the message it must give.
struct Broken {
  const char* field;
  json value;  // null: the field is removed
  const char* says;
};

void expect_each_rejected(const json& good, const std::function<void(const json&)>& read,
                          const std::vector<Broken>& cases) {
  EXPECT_NO_THROW(read(good));
  for (const Broken& b : cases) {
    json j = good;
    if (b.value.is_null())
      j.erase(b.field);
    else
      j[b.field] = b.value;
    const std::string got = error_of([&] { read(j); });
    EXPECT_EQ(got, std::string("descriptor.") + b.field + ": " + b.says) << b.field;
  }
}

TEST(Job, APlanJobRejectsEachMalformedFieldByName) {
  expect_each_rejected(
      to_json(plan()), [](const json& j) { plan_job(j); },
      {{"kind", "train", "expected \"plan\", got \"train\""},
       {"split", "validation", "expected \"test\" or \"train\", got \"validation\""},
       {"maps", 0, "must be in 1..1000000000, got 0"},
       {"maps", 2.5, "expected an integer"},
       {"seed", -1, "expected a non-negative integer"},
       {"simulations", nullptr, "missing"},
       {"trajectories", "30", "expected an integer"},
       {"planner", json::array(), "expected an object"},
       {"planer", json::object(), "unknown key"}});
}

TEST(Job, ATrainJobRejectsEachMalformedFieldByName) {
  expect_each_rejected(
      to_json(train()), [](const json& j) { train_job(j); },
      {{"kind", nullptr, "missing"},
       {"arch", "transformer", "expected \"bel\" or \"nobel\", got \"transformer\""},
       {"lr", 0, "must be > 0, got 0"},
       {"lr", "fast", "expected a number"},
       {"seed", 1.5, "expected a non-negative integer"},
       {"maps", nullptr, "missing"},
       {"train_dataset", 7, "expected a string"},
       {"test_datasets", "bbbb", "expected an array of strings"},
       {"training", nullptr, "missing"}});
  json j = to_json(train());
  j["test_datasets"] = {"x", 3};
  EXPECT_EQ(error_of([&] { train_job(j); }), "descriptor.test_datasets[1]: expected a string");
  EXPECT_EQ(error_of([&] { train_job(to_json(train()), "job 42: descriptor"); }),
            "(no InputError)");
  j = to_json(train());
  j.erase("lr");
  EXPECT_EQ(error_of([&] { train_job(j, "job 42: descriptor"); }),
            "job 42: descriptor.lr: missing");
}

TEST(Job, ABoundJobRejectsEachMalformedFieldByName) {
  expect_each_rejected(
      to_json(bound()), [](const json& j) { bound_job(j); },
      {{"kind", "plan", "expected \"bound\", got \"plan\""},
       {"test_datasets", json::array(), "empty"},
       {"train_simulations", -5, "must be in 0..4294967295, got -5"},
       {"window", 0, "must be in 1..1000000000, got 0"},
       {"include_final", 1, "expected true or false"},
       {"distractors", "near",
        "expected \"any-free\", \"avoid-visited\" or \"seen-empty\", got \"near\""},
       {"min_history", -1, "must be in 0..1000000000, got -1"},
       {"seeds", json::array(), "expected a non-empty array"},
       {"conditions", nullptr, "missing"},
       {"map_set", "0", "expected an integer"},
       {"point", 3, "expected an object"},
       {"extra", 1, "unknown key"}});
}

TEST(Job, ResultPayloadsRejectEachMalformedFieldByName) {
  auto read_plan = [](const json& j) { plan_result(j, "descriptor"); };
  expect_each_rejected(to_json(plan_res()), read_plan,
                       {{"dataset_id", nullptr, "missing"},
                        {"content_hash", 5, "expected a string"},
                        {"bytes", -1, "expected a non-negative integer"},
                        {"trajectories", 1.5, "expected an integer"},
                        {"samples", -3, "must be in 0..9223372036854775807, got -3"},
                        {"mean_steps", "20", "expected a number"},
                        {"reach_rate", 1.5, "must be <= 1, got 1.5"}});
  auto read_train = [](const json& j) { train_result(j, "descriptor"); };
  expect_each_rejected(to_json(TrainResult{}), read_train,
                       {{"train", nullptr, "missing"},
                        {"metrics", json::array(), "expected an object"},
                        {"bounds", json::array(), "unknown key"}});
  EXPECT_EQ(error_of([] { train_result(json::array()); }), "payload: not an object");
}

TEST(Job, KindAndStateNamesRoundTripAndUnknownNamesAreRefused) {
  for (JobKind k : {JobKind::kPlan, JobKind::kTrain, JobKind::kBound})
    EXPECT_EQ(parse_kind(kind_name(k)), k);
  for (JobState s : {JobState::kPending, JobState::kAssigned, JobState::kRunning, JobState::kDone,
                     JobState::kFailed})
    EXPECT_EQ(parse_state(state_name(s)), s);
  EXPECT_THROW(parse_kind("planner"), InputError);
  EXPECT_THROW(parse_state("lost"), InputError);
}

}  // namespace
}  // namespace tom::coord
