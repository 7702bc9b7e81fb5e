// Discovery and DynamicReader (workers/dds/dds_dynamic.h): built-in topics and
// readers whose type comes from XTypes type lookup (DDS domains: kDdsDynamic).
#include "workers/dds/dds_dynamic.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <limits>
#include <nlohmann/json.hpp>
#include <thread>

#include "tests/workers/domains.h"
#include "tests/workers/e2e_util.h"
#include "workers/protocol/protocol.h"

namespace tom::dds {
namespace {

// The generic layer is tested with tomsweep's messages (workers/protocol/).
using protocol::Dataset;
using protocol::Job;
using protocol::JobKind;
using protocol::kDatasetTopic;
using protocol::kJobTopic;
using protocol::kProgressTopic;
using protocol::kWorkerTopic;
using protocol::Progress;
using protocol::Worker;
namespace qos = protocol::qos;

// This file's DDS domain ids (tests/workers/domains.h).
constexpr tom::test_domains::Range kDomains = tom::test_domains::kDdsDynamic;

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

// Cyclone puts no type information in the built-in samples of endpoints of
// the same process, so the writers of these tests run in another process:
// this test program again, running only the helper below.
class WriterProcess {
 public:
  // Starts the helper writing `what` (worker, progress, dataset, job) on `domain`.
  WriterProcess(const std::string& what, int domain) {
    pid_ = fork();
    if (pid_ == 0) {
      prctl(PR_SET_PDEATHSIG, SIGKILL);
      setenv("TOM_DYNAMIC_WRITER", what.c_str(), 1);
      setenv("TOM_DYNAMIC_DOMAIN", std::to_string(domain).c_str(), 1);
      const char* argv[] = {"workers_tests", "--gtest_also_run_disabled_tests",
                            "--gtest_filter=DynamicReaderHelper.DISABLED_WritesForAnotherProcess",
                            nullptr};
      execv("/proc/self/exe", const_cast<char**>(argv));
      _exit(127);
    }
  }
  ~WriterProcess() {
    ::kill(pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
  }
  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
};

// Not a test: the writer side of the tests below (see WriterProcess). Writes
// for at most 60 s.
TEST(DynamicReaderHelper, DISABLED_WritesForAnotherProcess) {
  const char* what = std::getenv("TOM_DYNAMIC_WRITER");
  const char* domain = std::getenv("TOM_DYNAMIC_DOMAIN");
  if (!what || !domain) GTEST_SKIP() << "started by WriterProcess only";
  Participant p(static_cast<uint32_t>(std::atoi(domain)), local_config());
  const std::string w = what;
  const auto end = std::chrono::steady_clock::now() + 60s;
  if (w == "worker") {
    Topic<Worker> t(p);
    Writer<Worker> wr(p, t, qos::worker());
    Worker m;
    m.worker_id = "host-a:12";
    m.host = "host-a";
    m.pid = -7;
    m.roles = {JobKind::kPlan, JobKind::kTrain};
    m.total_slots = 3;
    m.free_slots = 2;
    m.domain_id = kDomains[0];
    m.running_job_ids = {"ab", "cd"};
    m.version = "tomsweep 0.1.0";
    wr.write(m);
    while (std::chrono::steady_clock::now() < end) std::this_thread::sleep_for(100ms);
  } else if (w == "progress") {
    Topic<Progress> t(p);
    Writer<Progress> wr(p, t, qos::progress());
    Progress m;
    m.job_id = "j1";
    m.step = 5;
    m.total_steps = std::numeric_limits<uint64_t>::max();
    m.loss = std::nan("");
    m.accuracy = 0.25;
    while (std::chrono::steady_clock::now() < end) {
      wr.write(m);
      std::this_thread::sleep_for(50ms);
    }
  } else if (w == "dataset") {
    Topic<Dataset> t(p);
    Writer<Dataset> wr(p, t, qos::dataset());
    Dataset old;
    old.dataset_id = "old";
    wr.write(old);
    Dataset m;
    m.dataset_id = "new";
    m.chunk = {1, 2, 3, 4, 5, 6, 7};
    // "new" only once a reader is there, so that a volatile reader gets it.
    while (std::chrono::steady_clock::now() < end) {
      if (wr.wait_for_matched(1, 100ms)) {
        std::this_thread::sleep_for(500ms);
        wr.write(m);
        while (std::chrono::steady_clock::now() < end) std::this_thread::sleep_for(100ms);
      }
    }
  } else if (w == "job") {
    Topic<Job> t(p);
    Writer<Job> wr(p, t, qos::job());
    Topic<Worker> tw(p);
    Reader<Worker> rw(p, tw, qos::worker_reader());
    while (std::chrono::steady_clock::now() < end) std::this_thread::sleep_for(100ms);
  }
}

TEST(DynamicReader, DecodesEveryFieldOfASampleFromAnotherProcessByName) {
  WriterProcess writer("worker", kDomains[0]);
  Participant sub(kDomains[0], local_config());
  Discovery d(sub);
  ASSERT_TRUE(discover(d, 20, [&] { return !remote_writers(d, kWorkerTopic).empty(); }));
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
  WriterProcess writer("progress", kDomains[1]);
  Participant sub(kDomains[1], local_config());
  Discovery d(sub);
  ASSERT_TRUE(discover(d, 20, [&] { return !remote_writers(d, kProgressTopic).empty(); }));
  const auto writers = remote_writers(d, kProgressTopic);
  EXPECT_FALSE(writers[0].qos.reliable);
  DynamicReader r(sub, kProgressTopic, writers, 10s);
  EXPECT_FALSE(r.qos().reliable);
  EXPECT_EQ(r.qos().durability, EndpointQos::Durability::kVolatile);
  const auto lines = take_n(r, 1, 10);
  ASSERT_FALSE(lines.empty());
  const json j = json::parse(lines[0]);
  EXPECT_EQ(j["job_id"], "j1");
  EXPECT_EQ(j["step"], 5);
  EXPECT_EQ(j["total_steps"].get<uint64_t>(), std::numeric_limits<uint64_t>::max());
  EXPECT_TRUE(j["loss"].is_null());
  EXPECT_DOUBLE_EQ(j["accuracy"].get<double>(), 0.25);
}

TEST(DynamicReader, ShortensLongSequencesAndCanSkipTheHistory) {
  WriterProcess writer("dataset", kDomains[2]);
  Participant sub(kDomains[2], local_config());
  Discovery d(sub);
  ASSERT_TRUE(discover(d, 20, [&] { return !remote_writers(d, kDatasetTopic).empty(); }));
  DynamicReaderOptions o;
  o.max_elements = 3;
  o.history = false;
  DynamicReader r(sub, kDatasetTopic, remote_writers(d, kDatasetTopic), 10s, o);
  EXPECT_EQ(r.qos().durability, EndpointQos::Durability::kVolatile);
  const auto lines = take_n(r, 1, 10);
  ASSERT_EQ(lines.size(), 1u);  // not "old": written before the reader
  const json j = json::parse(lines[0]);
  EXPECT_EQ(j["dataset_id"], "new");
  EXPECT_EQ(j["chunk"], json::array({1, 2, 3, "...(+4 more)"}));
}

TEST(Discovery, ListsTheWritersAndReadersOfAnotherProcessWithTheirQos) {
  WriterProcess writer("job", kDomains[3]);
  Participant b(kDomains[3], local_config());
  Discovery d(b);
  ASSERT_TRUE(discover(d, 20, [&] {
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
  bool found_writer = false, found_self = false;
  for (const auto& p : d.participants()) {
    if (p.guid == job.participant_guid) {
      found_writer = true;
      EXPECT_FALSE(p.local);
      EXPECT_EQ(p.pid, std::to_string(writer.pid()));
      EXPECT_EQ(p.process, "workers_tests");
    }
    found_self |= p.local;
  }
  EXPECT_TRUE(found_writer);
  EXPECT_TRUE(found_self);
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
        e2e::coordinator_args(dir_ + "/ledger.sqlite", std::to_string(domain), e2e::kTiny, "30"),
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
  start(kDomains[4]);
  EXPECT_DEATH(read_jobs(kDomains[4], true), "");
}

TEST_F(StringKeyFromAnotherProcess, WithTheWorkaroundEveryJobIsDecoded) {
  start(kDomains[5]);
  Participant p(kDomains[5], local_config());
  Discovery d(p);
  ASSERT_TRUE(discover(d, 30, [&] { return !remote_writers(d, kJobTopic).empty(); }));
  DynamicReader r(p, kJobTopic, remote_writers(d, kJobTopic), 10s);
  // tiny.toml expands to 11 jobs: 3 planner, 8 trainer.
  const auto lines = take_n(r, 11, 20);
  ASSERT_EQ(lines.size(), 11u);
  for (const auto& l : lines) {
    const json j = json::parse(l);
    EXPECT_EQ(j["job_id"].get<std::string>().size(), 16u) << l;
    EXPECT_TRUE(j["kind"] == "JOB_PLANNER" || j["kind"] == "JOB_TRAINER") << l;
    EXPECT_TRUE(json::parse(j["descriptor_json"].get<std::string>()).is_object()) << l;
  }
}

}  // namespace
}  // namespace tom::dds
