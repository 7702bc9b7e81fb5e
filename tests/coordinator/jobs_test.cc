#include "coordinator/campaign/jobs.h"

#include <map>
#include <set>
#include <string>

#include <gtest/gtest.h>

#include "sim/base/error.h"
#include "sim/dataset.h"

namespace tom::coord {
namespace {

using nlohmann::json;

Campaign campaign(const std::string& extra_grid = "", const std::string& tail = "") {
  return parse_campaign(R"(name = "jobs"
root_seed = 11
[grid]
maps = [5, 15]
lr = [0.0005, 0.001]
seed = [1, 2, 3]
arch = ["bel", "nobel"]
test_agents = [250, 50]
)" + extra_grid + tail,
                        "jobs.toml");
}

std::vector<const Job*> of_kind(const std::vector<Job>& jobs, JobKind k) {
  std::vector<const Job*> out;
  for (const Job& j : jobs)
    if (j.kind == k) out.push_back(&j);
  return out;
}

TEST(Jobs, ExpandsOnePlannerJobPerMapSetAndAgentAndOneTrainerPerGridPoint) {
  const auto jobs = expand_jobs(campaign());
  const auto plans = of_kind(jobs, JobKind::kPlan);
  const auto trains = of_kind(jobs, JobKind::kTrain);
  ASSERT_EQ(plans.size(), 4u);    // 2 test sets (250, 50 sims) + 2 train sets (5, 15 maps)
  EXPECT_EQ(trains.size(), 24u);  // 2 maps x 2 lr x 3 seeds x 2 archs
  // Order: test sets, train sets, trainers.
  EXPECT_EQ(plans[0]->descriptor.at("split"), "test");
  EXPECT_EQ(plans[0]->descriptor.at("simulations"), 50);
  EXPECT_EQ(plans[1]->descriptor.at("simulations"), 250);
  EXPECT_EQ(plans[2]->descriptor.at("split"), "train");
  EXPECT_EQ(plans[2]->descriptor.at("maps"), 5);
  EXPECT_EQ(plans[3]->descriptor.at("maps"), 15);
  EXPECT_EQ(jobs[4].kind, JobKind::kTrain);
  std::set<std::string> ids;
  for (const Job& j : jobs) {
    EXPECT_TRUE(ids.insert(j.id).second) << "duplicate id " << j.id;
    EXPECT_EQ(j.id, job_id(j.descriptor));
    EXPECT_EQ(j.id.size(), 16u);
  }
}

TEST(Jobs, IdsAreStableAcrossExpansionsAndRuns) {
  const auto a = expand_jobs(campaign());
  const auto b = expand_jobs(campaign());
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i].id, b[i].id);
  // The hash of a fixed descriptor never changes between builds, so ids in old
  // ledgers stay valid (value computed independently: FNV-1a 64 of
  // {"arch":"bel","kind":"train","lr":0.0005,"seed":3}).
  EXPECT_EQ(job_id(json{{"kind", "train"}, {"lr", 0.0005}, {"seed", 3}, {"arch", "bel"}}),
            "e4c4dc840aa45867");
  EXPECT_EQ(job_id(json::parse(R"({"b":1,"a":[1,2]})")),
            job_id(json::parse(R"({"a":[1,2],"b":1})")));
}

TEST(Jobs, TrainerDescriptorHasTheDocumentedKeysAndDependsOnItsDatasets) {
  const auto jobs = expand_jobs(campaign());
  const auto plans = of_kind(jobs, JobKind::kPlan);
  const Job& t = *of_kind(jobs, JobKind::kTrain).front();
  std::set<std::string> keys;
  for (auto it = t.descriptor.begin(); it != t.descriptor.end(); ++it) keys.insert(it.key());
  EXPECT_EQ(keys, (std::set<std::string>{"kind", "arch", "lr", "seed", "maps", "train_dataset",
                                         "test_datasets", "training"}));
  EXPECT_EQ(t.descriptor.at("maps"), 5);
  EXPECT_EQ(t.descriptor.at("arch"), "bel");
  EXPECT_EQ(t.descriptor.at("train_dataset"), plans[2]->id);
  // test_datasets follow test_agents order (sorted: 50 then 250).
  EXPECT_EQ(t.descriptor.at("test_datasets"), json({plans[0]->id, plans[1]->id}));
  EXPECT_EQ(t.deps, (std::vector<std::string>{plans[2]->id, plans[0]->id, plans[1]->id}));
  for (const Job* p : plans) EXPECT_TRUE(p->deps.empty());
}

TEST(Jobs, PlannerDescriptorHasTheDocumentedKeysAndValidSettings) {
  const auto jobs = expand_jobs(campaign());
  const Job& p = jobs[2];
  std::set<std::string> keys;
  for (auto it = p.descriptor.begin(); it != p.descriptor.end(); ++it) keys.insert(it.key());
  EXPECT_EQ(keys, (std::set<std::string>{"kind", "split", "maps", "seed", "simulations",
                                         "trajectories", "planner"}));
  EXPECT_TRUE(p.descriptor.at("planner").contains("map"));
  EXPECT_TRUE(p.descriptor.at("planner").contains("view"));
  EXPECT_FALSE(p.descriptor.at("planner").contains("test_maps"));
  for (const Job* j : of_kind(jobs, JobKind::kPlan))
    EXPECT_NO_THROW(sim::validate(dataset_settings(j->descriptor)));
}

TEST(Jobs, MapSetSeedsDependOnTheSplitNotTheMapCountSoSetsNest) {
  const auto jobs = expand_jobs(campaign());
  const json& test = jobs[0].descriptor;
  const json& five = jobs[2].descriptor;
  const json& fifteen = jobs[3].descriptor;
  EXPECT_EQ(five.at("seed"), fifteen.at("seed"));
  EXPECT_EQ(five.at("seed").get<uint64_t>(), map_set_seed(11, sim::Split::kTrain));
  EXPECT_EQ(test.at("seed").get<uint64_t>(), map_set_seed(11, sim::Split::kTest));
  EXPECT_NE(test.at("seed"), five.at("seed"));
  const auto s5 = dataset_settings(five), s15 = dataset_settings(fifteen),
             st = dataset_settings(test);
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(sim::map_seed(s5, i), sim::map_seed(s15, i));
    for (int k = 0; k < st.maps; ++k) EXPECT_NE(sim::map_seed(s15, i), sim::map_seed(st, k));
  }
}

TEST(Jobs, DatasetSettingsFollowTheDescriptor) {
  const Campaign c = campaign("",
                              "[planner]\ntrajectories = 4\nstep_cap = 33\nrollout = \"random\"\n"
                              "test_maps = 3\n[map]\nwidth = 9\n[view]\nocclusion = true\n");
  const auto jobs = expand_jobs(c);
  const sim::DatasetSettings test = dataset_settings(jobs[0].descriptor);
  EXPECT_EQ(test.split, sim::Split::kTest);
  EXPECT_EQ(test.maps, 3);
  EXPECT_EQ(test.simulations, (std::vector<int>{50}));
  EXPECT_EQ(test.planner.simulations, 50);
  const sim::DatasetSettings train = dataset_settings(jobs[2].descriptor);
  EXPECT_EQ(train.split, sim::Split::kTrain);
  EXPECT_EQ(train.maps, 5);
  EXPECT_EQ(train.trajectories, 4);
  EXPECT_EQ(train.simulations, (std::vector<int>{250}));
  EXPECT_EQ(train.episode.step_cap, 33);
  EXPECT_EQ(train.planner.rollout, sim::Rollout::kRandom);
  EXPECT_EQ(train.map.width, 9);
  EXPECT_TRUE(train.view.occlusion);
  EXPECT_TRUE(train.own);
  EXPECT_THROW(dataset_settings(jobs.back().descriptor), InputError);
  EXPECT_THROW(dataset_settings(json{{"kind", "plan"}}), InputError);
}

TEST(Jobs, APlannerAxisMultipliesDatasetsAndATrainingAxisDoesNot) {
  const auto base = expand_jobs(campaign());
  const auto rollout = expand_jobs(campaign("rollout = [\"toward-sample\", \"random\"]\n"));
  const auto history = expand_jobs(campaign("min_history = [0, 2]\n"));
  EXPECT_EQ(of_kind(rollout, JobKind::kPlan).size(), 8u);
  EXPECT_EQ(of_kind(rollout, JobKind::kTrain).size(), 48u);
  EXPECT_EQ(of_kind(history, JobKind::kPlan).size(), 4u);
  EXPECT_EQ(of_kind(history, JobKind::kTrain).size(), 48u);
  // A training axis leaves the datasets (and so their ids) untouched.
  for (size_t i = 0; i < 4; ++i) EXPECT_EQ(history[i].id, base[i].id);
  // Each trainer names its axis values and uses the matching datasets.
  std::map<std::string, std::string> rollout_of_plan;
  for (const Job* p : of_kind(rollout, JobKind::kPlan))
    rollout_of_plan[p->id] = p->descriptor.at("planner").at("rollout");
  for (const Job* t : of_kind(rollout, JobKind::kTrain)) {
    const std::string r = t->descriptor.at("rollout");
    for (const std::string& d : t->deps) EXPECT_EQ(rollout_of_plan.at(d), r);
  }
}

TEST(Jobs, TrainingConfigMergesTrainingKeysAndTrainingAxesOnly) {
  const auto jobs = expand_jobs(campaign("min_history = [2]\nrollout = [\"random\"]\n",
                                         "[training]\nmax_epochs = 7\nl1 = 0.0005\n"
                                         "reduction = \"mean\"\nvalidation_maps = 2\n"));
  const Job& t = jobs.back();
  EXPECT_EQ(t.descriptor.at("min_history"), 2);
  EXPECT_EQ(t.descriptor.at("rollout"), "random");
  EXPECT_EQ(
      t.descriptor.at("training"),
      json({{"max_epochs", 7}, {"l1", 0.0005}, {"reduction", "mean"}, {"validation_maps", 2}}));
  const json cfg = training_config(t.descriptor);
  EXPECT_EQ(cfg, json({{"arch", "nobel"},
                       {"lr", 0.001},
                       {"seed", 3},
                       {"max_epochs", 7},
                       {"l1", 0.0005},
                       {"min_history", 2},
                       {"reduction", "mean"},
                       {"validation_maps", 2}}));
  EXPECT_THROW(training_config(jobs.front().descriptor), InputError);
}

TEST(Jobs, TheRootSeedChangesDatasetsAndSoEveryId) {
  const auto a = expand_jobs(campaign());
  Campaign c = campaign();
  c.root_seed = 12;
  const auto b = expand_jobs(c);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) EXPECT_NE(a[i].id, b[i].id);
}

TEST(Jobs, SummariesNameTheGridPoint) {
  const auto jobs = expand_jobs(campaign("min_history = [2]\n"));
  EXPECT_EQ(job_summary(jobs[0].descriptor), "plan test maps=10 sims=50");
  EXPECT_EQ(job_summary(jobs[4].descriptor),
            "train maps=5 arch=bel lr=0.0005 seed=1 min_history=2");
}

TEST(Jobs, ParsesKindNames) {
  EXPECT_EQ(parse_kind("plan"), JobKind::kPlan);
  EXPECT_STREQ(kind_name(parse_kind("train")), "train");
  EXPECT_STREQ(kind_name(parse_kind("bound")), "bound");
  EXPECT_THROW(parse_kind("eval"), InputError);
}

Campaign world() {
  return parse_campaign(R"(name = "world"
root_seed = 5
[grid]
detection = [0.8]
rollout = ["random"]
[bound]
window = [3, 5]
placements = 2
map_sets = 2
vary = "one-at-a-time"
)",
                        "world.toml");
}

TEST(Jobs, AOneAtATimeWorldSweepGivesTheDefaultsThenEachValueAloneOnEveryMapSet) {
  const auto jobs = expand_jobs(world());
  const auto plans = of_kind(jobs, JobKind::kPlan);
  const auto bounds = of_kind(jobs, JobKind::kBound);
  EXPECT_TRUE(of_kind(jobs, JobKind::kTrain).empty());
  // Datasets: defaults, detection 0.8, random rollout, each on 2 map sets; the window
  // points reuse the defaults' datasets.
  ASSERT_EQ(plans.size(), 6u);
  // Points {}, detection, rollout, window 3, window 5 on 2 map sets.
  ASSERT_EQ(bounds.size(), 10u);
  const json& base = bounds[0]->descriptor;
  EXPECT_EQ(base["point"], json::object());
  EXPECT_EQ(base["window"], 5);
  EXPECT_EQ(base["include_final"], true);
  EXPECT_EQ(base["distractors"], "any-free");
  EXPECT_EQ(base["seeds"], (json{1, 2}));
  EXPECT_EQ(base["conditions"], (json{"all"}));
  EXPECT_EQ(base["train_simulations"], 250);
  EXPECT_EQ(bounds[0]->deps, base["test_datasets"].get<std::vector<std::string>>());
  // The defaults' dataset has the default detection and rollout, not the axis values.
  std::map<std::string, json> plan_desc;
  for (const Job* p : plans) plan_desc[p->id] = p->descriptor;
  const json& d0 = plan_desc.at(base["test_datasets"][0]);
  EXPECT_EQ(d0["planner"]["detection"], 1.0);
  EXPECT_EQ(d0["planner"]["rollout"], "toward-sample");
  EXPECT_EQ(d0["split"], "test");
  EXPECT_EQ(d0["seed"], test_map_set_seed(5, 0));
  EXPECT_EQ(d0["seed"], map_set_seed(5, sim::Split::kTest));
  // Map set 1 of the defaults: other maps, same settings.
  const json& b1 = bounds[1]->descriptor;
  EXPECT_EQ(b1["map_set"], 1);
  const json& d1 = plan_desc.at(b1["test_datasets"][0]);
  EXPECT_EQ(d1["seed"], test_map_set_seed(5, 1));
  EXPECT_NE(d1["seed"], d0["seed"]);
  EXPECT_EQ(d1["planner"], d0["planner"]);
  const json& det = bounds[2]->descriptor;
  EXPECT_EQ(det["point"], (json{{"detection", 0.8}}));
  EXPECT_EQ(plan_desc.at(det["test_datasets"][0])["planner"]["detection"], 0.8);
  EXPECT_EQ(plan_desc.at(det["test_datasets"][0])["planner"]["rollout"], "toward-sample");
  const json& w3 = bounds[6]->descriptor;
  EXPECT_EQ(w3["point"], (json{{"window", 3}}));
  EXPECT_EQ(w3["test_datasets"], base["test_datasets"]);
  EXPECT_EQ(job_summary(w3), "bound window=3 include_final=true map_set=0 window=3");
  // Planner jobs come first, so every bound job's deps precede it.
  std::set<std::string> seen;
  for (const Job& j : jobs) {
    for (const auto& d : j.deps) EXPECT_TRUE(seen.count(d)) << j.id;
    seen.insert(j.id);
  }
  EXPECT_EQ(expand_jobs(world())[9].id, jobs[9].id);
}

TEST(Jobs, ATrainingCampaignWithABoundTableGetsBoundJobsOnItsTestDatasets) {
  const auto jobs = expand_jobs(campaign("", "[bound]\nwindow = [4, 5]\n"));
  const auto bounds = of_kind(jobs, JobKind::kBound);
  ASSERT_EQ(bounds.size(), 2u);
  EXPECT_EQ(bounds[0]->descriptor["test_datasets"].size(), 2u);  // test_agents 250 and 50
  EXPECT_EQ(bounds[0]->descriptor["train_simulations"], 250);
  EXPECT_EQ(of_kind(jobs, JobKind::kTrain).size(), 2u * 2 * 3 * 2);
  // The trainer jobs and their ids are those of the campaign without [bound].
  const auto plain = expand_jobs(campaign());
  EXPECT_EQ(of_kind(plain, JobKind::kTrain)[0]->id, of_kind(jobs, JobKind::kTrain)[0]->id);
}

TEST(Jobs, BoundDescriptorsAreCheckedFieldByField) {
  const json d = expand_jobs(world())[6].descriptor;
  ASSERT_EQ(d["kind"], "bound");
  const BoundJob b = bound_job(d);
  EXPECT_EQ(b.window, 5);
  EXPECT_EQ(b.seeds, (std::vector<uint64_t>{1, 2}));
  EXPECT_EQ(b.test_datasets.size(), 1u);
  json bad = d;
  bad["seeds"] = json::array();
  EXPECT_THROW(bound_job(bad), InputError);
  bad = d;
  bad.erase("window");
  EXPECT_THROW(bound_job(bad), InputError);
  EXPECT_THROW(bound_job(json{{"kind", "plan"}}), InputError);
}

TEST(Jobs, ChunkedExpansionHandsOnTheSameJobsInTheSameOrderNeverMoreThanAChunk) {
  const Campaign c = campaign("", "[bound]\nwindow = [4, 5]\n");
  const auto whole = expand_jobs(c);
  ASSERT_GT(whole.size(), 20u);
  for (size_t chunk : {size_t{1}, size_t{5}, size_t{7}, whole.size(), size_t{100000}}) {
    std::vector<Job> joined;
    size_t calls = 0;
    expand_jobs_in_chunks(c, kDefaultMaxJobs, chunk, [&](std::vector<Job>& jobs) {
      ++calls;
      EXPECT_FALSE(jobs.empty());
      EXPECT_LE(jobs.size(), chunk);
      for (Job& j : jobs) joined.push_back(std::move(j));
    });
    ASSERT_EQ(joined.size(), whole.size()) << "chunk " << chunk;
    for (size_t i = 0; i < whole.size(); ++i) {
      EXPECT_EQ(joined[i].id, whole[i].id) << "chunk " << chunk << ", job " << i;
      EXPECT_EQ(joined[i].deps, whole[i].deps);
      EXPECT_EQ(joined[i].descriptor, whole[i].descriptor);
    }
    EXPECT_EQ(calls, (whole.size() + chunk - 1) / chunk) << "chunk " << chunk;
  }
}

TEST(Jobs, ChunkedExpansionRefusesAnOversizedGridBeforeHandingOnAnyJob) {
  bool called = false;
  EXPECT_THROW(expand_jobs_in_chunks(campaign(), 3, 2, [&](std::vector<Job>&) { called = true; }),
               InputError);
  EXPECT_FALSE(called);
}

}  // namespace
}  // namespace tom::coord
