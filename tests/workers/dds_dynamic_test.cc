// Discovery and DynamicReader (workers/dds_dynamic.h): built-in topics and
// readers whose type comes from XTypes type lookup (DDS domains 40..43).
#include "workers/dds_dynamic.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

#include "tests/workers/e2e_util.h"

namespace tom::dds {
namespace {

using json = nlohmann::json;
using namespace std::chrono_literals;

// Updates `d` until `pred` holds or `seconds` pass.
template <class Pred>
bool discover(Discovery& d, double seconds, Pred pred) {
  return e2e::eventually(seconds, [&] {
    d.wait(100ms);
    d.update();
    return pred();
  });
}

std::vector<EndpointInfo> remote_writers(const Discovery& d, const std::string& topic) {
  std::vector<EndpointInfo> out;
  for (const auto& w : d.writers_of(topic))
    if (!w.local) out.push_back(w);
  return out;
}

std::vector<std::string> take_n(DynamicReader& r, size_t n, double seconds) {
  std::vector<std::string> lines;
  e2e::eventually(seconds, [&] {
    r.wait_for_data(100ms);
    for (auto& l : r.take_json()) lines.push_back(l);
    return lines.size() >= n;
  });
  return lines;
}

TEST(DynamicReader, DecodesEveryFieldOfAnotherParticipantsSamplesByName) {
  Participant pub(40, local_config());
  Participant sub(40, local_config());
  Topic<Worker> t(pub);
  Writer<Worker> w(pub, t, qos::worker());
  Worker m;
  m.worker_id = "host-a:12";
  m.host = "host-a";
  m.pid = -7;
  m.roles = {JobKind::kPlanner, JobKind::kTrainer};
  m.total_slots = 3;
  m.free_slots = 2;
  m.domain_id = 40;
  m.running_job_ids = {"ab", "cd"};
  m.version = "tomsweep 0.1.0";
  w.write(m);
  Discovery d(sub);
  ASSERT_TRUE(discover(d, 10, [&] { return !remote_writers(d, kWorkerTopic).empty(); }));
  DynamicReader r(sub, kWorkerTopic, remote_writers(d, kWorkerTopic), 10s);
  EXPECT_EQ(r.type_name(), "tomsweep::Worker");
  // Transient-local writer: the sample written before the reader existed.
  const auto lines = take_n(r, 1, 10);
  ASSERT_EQ(lines.size(), 1u);
  const json j = json::parse(lines[0]);
  EXPECT_EQ(j["worker_id"], "host-a:12");
  EXPECT_EQ(j["pid"], -7);
  EXPECT_EQ(j["roles"], json::array({"JOB_PLANNER", "JOB_TRAINER"}));
  EXPECT_EQ(j["total_slots"], 3);
  EXPECT_EQ(j["campaign_id"], "");
  EXPECT_EQ(j["running_job_ids"], json::array({"ab", "cd"}));
  EXPECT_EQ(j["version"], "tomsweep 0.1.0");
  // Field order is the type's.
  EXPECT_EQ(lines[0].find("{\"worker_id\""), 0u) << lines[0];
}

TEST(DynamicReader, ReadsABestEffortTopicBestEffortAndNanAsNull) {
  Participant pub(41, local_config());
  Participant sub(41, local_config());
  Topic<Progress> t(pub);
  Writer<Progress> w(pub, t, qos::progress());
  Discovery d(sub);
  ASSERT_TRUE(discover(d, 10, [&] { return !remote_writers(d, kProgressTopic).empty(); }));
  const auto writers = remote_writers(d, kProgressTopic);
  EXPECT_FALSE(writers[0].qos.reliable);
  DynamicReader r(sub, kProgressTopic, writers, 10s);
  EXPECT_FALSE(r.qos().reliable);
  EXPECT_EQ(r.qos().durability, EndpointQos::Durability::kVolatile);
  ASSERT_TRUE(w.wait_for_matched(1, 10s));
  Progress p;
  p.job_id = "j1";
  p.step = 5;
  p.total_steps = std::numeric_limits<uint64_t>::max();
  p.loss = std::nan("");
  p.accuracy = 0.25;
  std::vector<std::string> lines;
  // Best-effort: write until one arrives.
  e2e::eventually(10, [&] {
    w.write(p);
    r.wait_for_data(100ms);
    for (auto& l : r.take_json()) lines.push_back(l);
    return !lines.empty();
  });
  ASSERT_FALSE(lines.empty());
  const json j = json::parse(lines[0]);
  EXPECT_EQ(j["job_id"], "j1");
  EXPECT_EQ(j["step"], 5);
  EXPECT_EQ(j["total_steps"].get<uint64_t>(), std::numeric_limits<uint64_t>::max());
  EXPECT_TRUE(j["loss"].is_null());
  EXPECT_DOUBLE_EQ(j["accuracy"].get<double>(), 0.25);
}

TEST(DynamicReader, ShortensLongSequencesAndCanSkipTheHistory) {
  Participant pub(42, local_config());
  Participant sub(42, local_config());
  Topic<Dataset> t(pub);
  Writer<Dataset> w(pub, t, qos::dataset());
  Dataset old;
  old.dataset_id = "old";
  w.write(old);
  Discovery d(sub);
  ASSERT_TRUE(discover(d, 10, [&] { return !remote_writers(d, kDatasetTopic).empty(); }));
  DynamicReaderOptions o;
  o.max_elements = 3;
  o.history = false;
  DynamicReader r(sub, kDatasetTopic, remote_writers(d, kDatasetTopic), 10s, o);
  EXPECT_EQ(r.qos().durability, EndpointQos::Durability::kVolatile);
  ASSERT_TRUE(w.wait_for_matched(1, 10s));
  Dataset m;
  m.dataset_id = "new";
  m.chunk = {1, 2, 3, 4, 5, 6, 7};
  w.write(m);
  const auto lines = take_n(r, 1, 10);
  ASSERT_EQ(lines.size(), 1u);  // not "old": written before the reader
  const json j = json::parse(lines[0]);
  EXPECT_EQ(j["dataset_id"], "new");
  EXPECT_EQ(j["chunk"], json::array({1, 2, 3, "...(+4 more)"}));
}

TEST(Discovery, ListsAnotherParticipantsWritersAndReadersWithTheirQos) {
  Participant a(43, local_config());
  Participant b(43, local_config());
  Topic<Job> t(a);
  Writer<Job> w(a, t, qos::job());
  Topic<Worker> tw(a);
  Reader<Worker> rw(a, tw, qos::worker_reader());
  Discovery d(b);
  ASSERT_TRUE(discover(d, 10, [&] {
    bool reader = false;
    for (const auto& e : d.endpoints()) reader |= !e.writer && e.topic == kWorkerTopic;
    return reader && !remote_writers(d, kJobTopic).empty();
  }));
  const EndpointInfo job = remote_writers(d, kJobTopic).at(0);
  EXPECT_EQ(job.type, "tomsweep::Job");
  EXPECT_TRUE(job.has_type_info);
  EXPECT_EQ(reliability_name(job.qos), "reliable");
  EXPECT_EQ(durability_name(job.qos), "transient-local");
  EXPECT_EQ(history_name(job.qos), "keep-last 1");
  EXPECT_EQ(partition_name(job.qos), "");
  bool found_a = false, found_b = false;
  for (const auto& p : d.participants()) {
    if (p.guid == job.participant_guid) {
      found_a = true;
      EXPECT_FALSE(p.local);
      EXPECT_EQ(p.pid, std::to_string(getpid()));
    }
    found_b |= p.local;
  }
  EXPECT_TRUE(found_a);
  EXPECT_TRUE(found_b);
  for (const auto& e : d.endpoints())
    if (!e.writer && e.topic == kWorkerTopic) {
      EXPECT_EQ(liveliness_name(e.qos), "automatic inf");
    }
}

// Cyclone 0.10.2 gives the looked-up descriptor of a string-keyed type the
// DDS_TOPIC_FIXED_KEY flag; a sample from another process then aborts the
// reader in dds_stream_extract_key_from_data. The first test shows the bug
// (so the workaround is known to be needed), the second the workaround.
class StringKeyFromAnotherProcess : public testing::Test {
 protected:
  // A coordinator of the tiny campaign: it writes tomsweep/Job (key: a
  // string) at once, transient-local, and waits for workers that never come.
  void start(int domain) {
    dir_ = e2e::fresh_dir("dynamic_key_" + std::to_string(domain));
    coord_ = std::make_unique<e2e::Process>(
        std::vector<std::string>{"coordinator", e2e::kTiny, "--db", dir_ + "/ledger.sqlite",
                                 "--domain", std::to_string(domain), "--dds-config", "local"},
        dir_ + "/coord.log");
  }
  // Reads the coordinator's Jobs; returns how many arrived.
  static size_t read_jobs(int domain, bool keep_fixed_key_flag) {
    Participant p(static_cast<uint32_t>(domain), local_config());
    Discovery d(p);
    if (!discover(d, 30, [&] { return !remote_writers(d, kJobTopic).empty(); })) return 0;
    DynamicReaderOptions o;
    o.keep_fixed_key_flag = keep_fixed_key_flag;
    DynamicReader r(p, kJobTopic, remote_writers(d, kJobTopic), 10s, o);
    return take_n(r, 1, 20).size();
  }
  std::string dir_;
  std::unique_ptr<e2e::Process> coord_;
};

TEST_F(StringKeyFromAnotherProcess, WithoutTheWorkaroundTheFirstSampleCrashesCyclone) {
  // fork() at the statement: the coordinator is started once, and this
  // process holds no DDS entity yet when it forks.
  GTEST_FLAG_SET(death_test_style, "fast");
  start(44);
  EXPECT_DEATH(read_jobs(44, true), "");
}

TEST_F(StringKeyFromAnotherProcess, WithTheWorkaroundEveryJobIsDecoded) {
  start(45);
  Participant p(45, local_config());
  Discovery d(p);
  ASSERT_TRUE(discover(d, 30, [&] { return !remote_writers(d, kJobTopic).empty(); }));
  DynamicReader r(p, kJobTopic, remote_writers(d, kJobTopic), 10s);
  // tiny.toml: 2 maps x 2 seeds planner jobs, x 2 archs trainer jobs.
  const auto lines = take_n(r, 12, 20);
  ASSERT_GE(lines.size(), 1u);
  for (const auto& l : lines) {
    const json j = json::parse(l);
    EXPECT_EQ(j["job_id"].get<std::string>().size(), 16u) << l;
    EXPECT_TRUE(j["kind"] == "JOB_PLANNER" || j["kind"] == "JOB_TRAINER") << l;
    EXPECT_TRUE(json::parse(j["descriptor_json"].get<std::string>()).is_object()) << l;
  }
}

}  // namespace
}  // namespace tom::dds
