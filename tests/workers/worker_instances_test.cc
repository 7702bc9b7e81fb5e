// A worker gives its DDS instances back once a job is over: the Result
// instance of an attempt once the coordinator has committed the job, the
// Progress instance once the attempt ends. Without that every reader of the
// two topics (the coordinator's included) keeps one instance per job of the
// campaign for as long as the worker lives. Real coordinator and worker
// processes; this test reads both topics on their domain.
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <string>

#include "tests/workers/domains.h"
#include "tests/workers/e2e_util.h"
#include "workers/dds/dds.h"
#include "workers/protocol/protocol.h"

namespace tom {
namespace {

// This file's DDS domain ids (tests/workers/domains.h).
constexpr tom::test_domains::Range kDomains = tom::test_domains::kWorkerInstances;

using e2e::eventually;
using e2e::Process;

// Two planner jobs and one trainer job of one epoch: a few seconds.
constexpr const char* kOneTrainer = R"(name = "one-trainer"
root_seed = 5

[grid]
maps = [2]
lr = [0.001]
seed = [1]
arch = ["nobel"]
test_agents = [250]

[planner]
trajectories = 2
test_maps = 1

[training]
max_epochs = 1
min_epochs = 1
patience = 1
validation_maps = 1
)";

TEST(WorkerInstances,
     ResultAndProgressInstancesAreUnregisteredOnceTheJobIsDoneWhileTheWorkerLives) {
  const std::string dir = e2e::fresh_dir("instances");
  const std::string campaign = dir + "/one.toml";
  std::ofstream(campaign) << kOneTrainer;

  dds::Participant p(kDomains[0], dds::local_config());
  dds::Topic<protocol::Job> tj(p);
  dds::Topic<protocol::Progress> tp(p);
  dds::Topic<protocol::Result> tr(p);
  dds::Reader<protocol::Job> jobs(p, tj, protocol::qos::job());
  dds::Reader<protocol::Progress> progress(p, tp, protocol::qos::progress());
  dds::Reader<protocol::Result> results(p, tr, protocol::qos::result());

  Process coord(e2e::coordinator_args(dir + "/ledger.sqlite", kDomains.arg(0), campaign, "60"),
                dir + "/coord.log");
  Process worker(e2e::worker_args(kDomains.arg(0), dir + "/cache"), dir + "/worker.log");

  // The latest instance state seen per job (Job, Progress) or attempt (Result).
  std::map<std::string, protocol::JobState> state;
  std::map<std::string, dds::InstanceState> progress_state, result_state;
  auto poll = [&] {
    for (auto& s : jobs.take())
      if (s.info.valid) state[s.data.job_id] = s.data.state;
    for (auto& s : progress.take()) progress_state[s.data.job_id] = s.info.instance_state;
    for (auto& s : results.take())
      result_state[s.data.job_id + "#" + std::to_string(s.data.attempt)] = s.info.instance_state;
  };
  auto all_done = [&] {
    if (state.size() != 3) return false;
    for (const auto& [id, st] : state)
      if (st != protocol::JobState::kDone) return false;
    return true;
  };
  ASSERT_TRUE(eventually(120,
                         [&] {
                           poll();
                           return all_done();
                         }))
      << coord.log() << worker.log();
  ASSERT_EQ(result_state.size(), 3u) << worker.log();
  ASSERT_EQ(progress_state.size(), 3u) << worker.log();

  auto released = [](const std::map<std::string, dds::InstanceState>& m) {
    for (const auto& [key, st] : m)
      if (st != dds::InstanceState::kNoWriters) return false;
    return true;
  };
  EXPECT_TRUE(eventually(20, [&] {
    poll();
    return released(result_state) && released(progress_state);
  })) << worker.log();
  for (const auto& [key, st] : result_state) EXPECT_EQ(st, dds::InstanceState::kNoWriters) << key;
  for (const auto& [key, st] : progress_state) EXPECT_EQ(st, dds::InstanceState::kNoWriters) << key;
  // Released by the worker itself, not by its writers going away.
  EXPECT_EQ(worker.wait(0), -1) << "the worker exited: " << worker.log();
}

}  // namespace
}  // namespace tom
