// Tests of the worker's outbox (workers/nodes/outbox.h): plain files in a temp
// folder, no DDS.
#include "workers/nodes/outbox.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "tests/workers/e2e_util.h"

namespace tom::workers {
namespace {

namespace fs = std::filesystem;

protocol::Result result(const std::string& job, uint32_t attempt, bool ok) {
  protocol::Result r;
  r.job_id = job;
  r.attempt = attempt;
  r.worker_id = "host-a:42";
  r.campaign_id = "c1";
  r.ok = ok;
  r.payload_json = ok ? R"({"train":{"epochs_run":3},"metrics":{}})" : "";
  r.error = ok ? "" : "dataset d1 did not arrive within 600 s";
  r.dataset_id = ok ? "d1" : "";
  r.run_seconds = 12.5;
  return r;
}

// The (job, attempt) pairs held, in for_each order.
std::vector<std::string> held(const Outbox& box) {
  std::vector<std::string> out;
  box.for_each([&](const protocol::Result& r) {
    out.push_back(r.job_id + "-" + std::to_string(r.attempt));
  });
  return out;
}

TEST(Outbox, AResultSurvivesARestartWithEveryField) {
  const std::string dir = e2e::fresh_dir("outbox_restart");
  Outbox(dir).add(result("job1", 2, true));

  Outbox again(dir);
  EXPECT_TRUE(again.empty()) << "nothing is read before load()";
  EXPECT_TRUE(again.load().empty());
  ASSERT_EQ(again.size(), 1u);
  protocol::Result got;
  again.for_each([&](const protocol::Result& r) { got = r; });
  const protocol::Result want = result("job1", 2, true);
  EXPECT_EQ(got.job_id, want.job_id);
  EXPECT_EQ(got.attempt, want.attempt);
  EXPECT_EQ(got.worker_id, want.worker_id);
  EXPECT_EQ(got.campaign_id, want.campaign_id);
  EXPECT_EQ(got.ok, want.ok);
  EXPECT_EQ(got.payload_json, want.payload_json);
  EXPECT_EQ(got.error, want.error);
  EXPECT_EQ(got.dataset_id, want.dataset_id);
  EXPECT_DOUBLE_EQ(got.run_seconds, want.run_seconds);
  EXPECT_TRUE(fs::exists(again.path("job1", 2)));
}

TEST(Outbox, ContainsOnlyTheAttemptThatWasAdded) {
  Outbox box(e2e::fresh_dir("outbox_contains"));
  box.add(result("job1", 1, false));
  EXPECT_TRUE(box.contains("job1", 1));
  EXPECT_FALSE(box.contains("job1", 2));
  EXPECT_FALSE(box.contains("job2", 1));
}

TEST(Outbox, AddingTheSameAttemptAgainReplacesIt) {
  Outbox box(e2e::fresh_dir("outbox_replace"));
  box.add(result("job1", 1, false));
  box.add(result("job1", 1, true));
  ASSERT_EQ(box.size(), 1u);
  box.for_each([](const protocol::Result& r) { EXPECT_TRUE(r.ok); });
}

TEST(Outbox, DoneDropsEveryAttemptOfTheJobAndItsFilesOnly) {
  const std::string dir = e2e::fresh_dir("outbox_done");
  Outbox box(dir);
  box.add(result("job1", 1, false));
  box.add(result("job1", 2, true));
  box.add(result("job2", 1, true));
  const std::vector<protocol::Result> dropped = box.acknowledge_done("job1");
  ASSERT_EQ(dropped.size(), 2u);
  EXPECT_EQ(dropped[0].attempt, 1u);
  EXPECT_EQ(dropped[1].attempt, 2u);
  EXPECT_EQ(dropped[1].job_id, "job1");
  EXPECT_TRUE(box.acknowledge_done("job1").empty());
  EXPECT_EQ(held(box), std::vector<std::string>{"job2-1"});
  EXPECT_FALSE(fs::exists(box.path("job1", 1)));
  EXPECT_FALSE(fs::exists(box.path("job1", 2)));
  EXPECT_TRUE(fs::exists(box.path("job2", 1)));
  Outbox again(dir);
  again.load();
  EXPECT_EQ(held(again), std::vector<std::string>{"job2-1"});
}

TEST(Outbox, FailedForGoodDropsOnlyTheFailureReports) {
  Outbox box(e2e::fresh_dir("outbox_failed"));
  box.add(result("job1", 1, false));
  box.add(result("job1", 2, true));
  const std::vector<protocol::Result> dropped = box.acknowledge_failed("job1");
  ASSERT_EQ(dropped.size(), 1u);
  EXPECT_FALSE(dropped[0].ok);
  EXPECT_EQ(held(box), std::vector<std::string>{"job1-2"});
  EXPECT_FALSE(fs::exists(box.path("job1", 1)));
  box.acknowledge_done("job1");
  EXPECT_TRUE(box.empty());
}

TEST(Outbox, LoadKeepsOnlyTheGivenCampaignAndLeavesTheOthersOnDisk) {
  const std::string dir = e2e::fresh_dir("outbox_campaign");
  {
    Outbox box(dir);
    box.add(result("job1", 1, true));
    protocol::Result other = result("job9", 1, true);
    other.campaign_id = "c2";
    box.add(other);
  }
  Outbox mine(dir);
  mine.load("c1");
  EXPECT_EQ(held(mine), std::vector<std::string>{"job1-1"});
  EXPECT_TRUE(fs::exists(mine.path("job9", 1)));
  Outbox any(dir);
  any.load();
  EXPECT_EQ(held(any), (std::vector<std::string>{"job1-1", "job9-1"}));
}

TEST(Outbox, AnUnreadableFileIsReportedAndLeftAlone) {
  const std::string dir = e2e::fresh_dir("outbox_unreadable");
  Outbox(dir).add(result("job1", 1, true));
  std::ofstream(dir + "/broken-1.json") << R"({"job_id": "broken")";
  std::ofstream(dir + "/note.txt") << "not a result";
  Outbox box(dir);
  const std::vector<std::string> problems = box.load();
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_NE(problems[0].find("broken-1.json"), std::string::npos) << problems[0];
  EXPECT_EQ(held(box), std::vector<std::string>{"job1-1"});
  EXPECT_TRUE(fs::exists(dir + "/broken-1.json"));
}

TEST(Outbox, AResultIsHeldEvenWhenItCannotBeWritten) {
  const std::string dir = e2e::fresh_dir("outbox_unwritable");
  Outbox box(dir);
  fs::remove_all(dir);  // the folder is gone: the write must fail
  EXPECT_THROW(box.add(result("job1", 1, true)), std::runtime_error);
  EXPECT_TRUE(box.contains("job1", 1));
}

}  // namespace
}  // namespace tom::workers
