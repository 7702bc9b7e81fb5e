// tomsweep topics / tomsweep echo: generic DDS tools, run as real processes
// against a campaign, against ddsperf and against an empty domain (DDS
// domains: kTopics).
#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <sstream>
#include <thread>

#include "tests/workers/domains.h"
#include "tests/workers/e2e_util.h"
#include "workers/dds/dds.h"
#include "workers/protocol/protocol.h"

namespace tom {
namespace {

// This file's DDS domain ids (tests/workers/domains.h).
constexpr tom::test_domains::Range kDomains = tom::test_domains::kTopics;

using e2e::eventually;
using e2e::Process;
using json = nlohmann::json;

// Runs tomsweep with `args`; stdout to *out, stderr to *err; returns the exit code.
int tomsweep(const std::string& args, std::string* out, std::string* err,
             const std::string& env = {}) {
  static const std::string dir = e2e::fresh_dir("topics_cli");
  static int n = 0;
  const std::string base = dir + "/" + std::to_string(n++);
  const int rc = e2e::sh("(" + env + " " + e2e::kTomsweep + " " + args + " > " + base + ".out 2> " +
                         base + ".err)");
  *out = e2e::slurp(base + ".out");
  *err = e2e::slurp(base + ".err");
  return rc;
}

std::vector<json> json_lines(const std::string& text) {
  std::vector<json> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) out.push_back(json::parse(line));
  return out;
}

const json* find_topic(const json& view, const std::string& name) {
  for (const auto& t : view["topics"])
    if (t["name"] == name) return &t;
  return nullptr;
}

// The watched campaign's trainers run for minutes (tests/data/watch.toml), so
// every check below sees it live however loaded the machine is; the test
// stops it with SIGTERM at the end.
TEST(SlowTopics, DuringARunListTheCoordinatorBothWorkersAndAllSixTopicsAndEchoPrintsTheirSamples) {
  const std::string dir = e2e::fresh_dir("topics");
  const std::string watch = std::string(TOM_SOURCE_DIR) + "/tests/data/watch.toml";
  Process run({"run", watch, "--workers", "2", "--out", dir, "--domain", kDomains.arg(0)},
              dir + "/run.log");
  // Jobs running: the coordinator and both workers are on the domain.
  ASSERT_TRUE(eventually(60, [&] {
    return std::regex_search(run.log(), std::regex("done, [1-9] running"));
  })) << run.log();
  std::string out, err;
  const std::string dom = " --domain " + kDomains.arg(0) + " --dds-config local";

  // echo started late on the transient-local Job still prints every job.
  ASSERT_EQ(tomsweep("echo tomsweep/Campaign --json --count 1 --timeout 30" + dom, &out, &err), 0)
      << err;
  const size_t total = json::parse(out)["jobs_total"].get<size_t>();
  ASSERT_GT(total, 0u);
  ASSERT_EQ(
      tomsweep("echo tomsweep/Job --json --count " + std::to_string(total) + " --timeout 30" + dom,
               &out, &err),
      0)
      << err;
  std::set<std::string> ids;
  for (const auto& j : json_lines(out)) ids.insert(j["job_id"].get<std::string>());
  EXPECT_EQ(ids.size(), total) << out;
  EXPECT_NE(err.find("reading reliable transient-local"), std::string::npos) << err;

  // The text view, and an unknown topic: the topics that are there are
  // named, --timeout ends it.
  ASSERT_EQ(tomsweep("topics --seconds 2" + dom, &out, &err), 0) << err;
  EXPECT_NE(out.find("tomsweep/Result  type tomsweep::Result"), std::string::npos) << out;
  // A misspelt tomsweep topic is bad input at once; another program's topic
  // may still appear, so echo waits for it and names the topics that are there.
  EXPECT_EQ(tomsweep("echo tomsweep/Nope --timeout 5" + dom, &out, &err), 2);
  EXPECT_NE(err.find("'tomsweep/Nope' is no tomsweep topic"), std::string::npos) << err;
  EXPECT_EQ(tomsweep("echo other/Nope --timeout 5" + dom, &out, &err), 1);
  EXPECT_NE(err.find("no writer yet of 'other/Nope'"), std::string::npos) << err;
  EXPECT_NE(err.find("topics with writers on domain " + kDomains.arg(0) + ":"), std::string::npos)
      << err;

  // topics: every process, every topic, the QoS of every endpoint.
  ASSERT_EQ(tomsweep("topics --json --seconds 3" + dom, &out, &err), 0) << err;
  const json view = json::parse(out);
  int tomsweeps = 0;
  bool coordinator = false;
  for (const auto& p : view["participants"]) {
    tomsweeps += p["process"] == "tomsweep";
    coordinator |= p["pid"] == std::to_string(run.pid());
  }
  EXPECT_GE(tomsweeps, 3) << "the coordinator and both workers: " << out;
  EXPECT_TRUE(coordinator) << out;
  for (const char* t : {"tomsweep/Campaign", "tomsweep/Job", "tomsweep/Worker", "tomsweep/Progress",
                        "tomsweep/Result", "tomsweep/Dataset"})
    EXPECT_NE(find_topic(view, t), nullptr) << t << " in " << out;
  const json* job = find_topic(view, "tomsweep/Job");
  ASSERT_NE(job, nullptr);
  ASSERT_FALSE((*job)["writers"].empty());
  EXPECT_EQ((*job)["writers"][0]["qos"]["reliability"], "reliable");
  EXPECT_EQ((*job)["writers"][0]["qos"]["durability"], "transient-local");
  EXPECT_EQ((*job)["writers"][0]["qos"]["history"], "keep-last 1");
  EXPECT_EQ((*job)["writers"][0]["pid"], std::to_string(run.pid()));
  const json* progress = find_topic(view, "tomsweep/Progress");
  ASSERT_NE(progress, nullptr);
  ASSERT_EQ((*progress)["writers"].size(), 2u) << "one per worker";
  EXPECT_EQ((*progress)["writers"][0]["qos"]["reliability"], "best-effort");
  const json* worker = find_topic(view, "tomsweep/Worker");
  ASSERT_NE(worker, nullptr);
  ASSERT_FALSE((*worker)["writers"].empty());
  EXPECT_EQ((*worker)["writers"][0]["qos"]["liveliness"], "automatic 5s");

  // echo of the best-effort Progress: 20 JSON lines.
  ASSERT_EQ(tomsweep("echo tomsweep/Progress --json --count 20 --timeout 120" + dom, &out, &err), 0)
      << err;
  const auto lines = json_lines(out);
  ASSERT_EQ(lines.size(), 20u) << out;
  for (const auto& p : lines) {
    EXPECT_EQ(p["job_id"].get<std::string>().size(), 16u) << p;
    EXPECT_TRUE(p.contains("epoch") && p.contains("message")) << p;
  }
  EXPECT_NE(err.find("reading best-effort"), std::string::npos) << err;

  // Still running when every check is done: what was seen was a live run.
  EXPECT_EQ(run.wait(0), -1) << "the campaign ended before the checks did: " << run.log();
  run.terminate();
  EXPECT_EQ(run.wait(30), 1) << "run ends with exit 1 on SIGTERM: " << run.log();
}

TEST(Topics, WorkOnADomainWhereANonTomsweepProgramPublishes) {
  if (!std::filesystem::exists("/usr/bin/ddsperf"))
    GTEST_SKIP() << "ddsperf (Debian cyclonedds-tools) is not installed";
  const std::string env =
      "CYCLONEDDS_URI=file://" + std::string(TOM_SOURCE_DIR) + "/deploy/cyclonedds-local.xml";
  // Joined however the test ends (ddsperf stops itself after 25 s).
  struct Joined {
    std::thread t;
    ~Joined() { t.join(); }
  } perf{std::thread([&] {
    e2e::sh(env + " timeout 30 /usr/bin/ddsperf -i " + kDomains.arg(1) + " -D 25 pub 20Hz");
  })};
  std::string out, err;
  EXPECT_EQ(tomsweep("topics --json --seconds 3 --domain " + kDomains.arg(1), &out, &err, env), 0)
      << err;
  const json view = json::parse(out);
  bool ddsperf = false;
  for (const auto& p : view["participants"])
    ddsperf |= p["user_data"].get<std::string>().rfind("DDSPerf:", 0) == 0;
  EXPECT_TRUE(ddsperf) << out;
  // ddsperf's data topic in "pub" mode (keyed by a number, not a string).
  const std::string topic = "DDSPerfRDataKS";
  const json* data = find_topic(view, topic);
  ASSERT_NE(data, nullptr) << out;
  ASSERT_FALSE((*data)["writers"].empty()) << out;
  EXPECT_EQ(tomsweep("echo " + topic + " --json --count 3 --timeout 20 --domain " + kDomains.arg(1),
                     &out, &err, env),
            0)
      << err;
  EXPECT_EQ(json_lines(out).size(), 3u) << out;
}

TEST(Echo, OnAnEmptyDomainSaysNoWriterYetAndTimeoutEndsItWithExitOne) {
  std::string out, err;
  EXPECT_EQ(tomsweep("echo tomsweep/Progress --timeout 3 --domain " + kDomains.arg(2) +
                         " --dds-config local",
                     &out, &err),
            1);
  EXPECT_NE(err.find("no writer yet of 'tomsweep/Progress' on DDS domain " + kDomains.arg(2) +
                     "; waiting"),
            std::string::npos)
      << err;
  EXPECT_NE(err.find("no writer of 'tomsweep/Progress' on DDS domain " + kDomains.arg(2) +
                     " within --timeout 3s"),
            std::string::npos)
      << err;
  EXPECT_TRUE(out.empty()) << out;
}

// Issue 28: `echo tomsweep/Progress --count 2 --since-start` printed one
// sample twice. Here a writer sends samples that differ (epoch 1, 2, ...):
// echo prints two different ones.
TEST(Echo, CountAndSinceStartPrintEachSampleOnce) {
  dds::Participant p(kDomains[2], dds::local_config());
  dds::Topic<protocol::Progress> t(p);
  dds::Writer<protocol::Progress> w(p, t, protocol::qos::progress());
  std::atomic<bool> stop{false};
  struct Joined {
    std::thread t;
    ~Joined() { t.join(); }
  };
  Joined writer{std::thread([&] {
    protocol::Progress s;
    s.job_id = "job";
    s.worker_id = "w";
    for (uint32_t i = 1; !stop; ++i) {
      s.epoch = i;
      w.write(s);
      std::this_thread::sleep_for(std::chrono::milliseconds(300));
    }
  })};
  std::string out, err;
  const int rc = tomsweep(
      "echo tomsweep/Progress --json --count 2 --since-start --timeout 30 "
      "--domain " +
          kDomains.arg(2) + " --dds-config local",
      &out, &err);
  stop = true;
  EXPECT_EQ(rc, 0) << err;
  const std::vector<json> lines = json_lines(out);
  ASSERT_EQ(lines.size(), 2u) << out;
  EXPECT_NE(lines[0]["epoch"], lines[1]["epoch"]) << out;
}

TEST(Echo, EndsWithinASecondOfSigintOrSigterm) {
  const std::string dir = e2e::fresh_dir("echo_signal");
  for (int sig : {SIGINT, SIGTERM}) {
    const std::string n = std::to_string(sig);
    Process echo({"echo", "tomsweep/Job", "--domain", kDomains.arg(2), "--dds-config", "local"},
                 dir + "/echo" + n + ".log");
    Process topics({"topics", "--watch", "--domain", kDomains.arg(2), "--dds-config", "local"},
                   dir + "/topics" + n + ".log");
    // Both are in their loops once they have printed something.
    ASSERT_TRUE(eventually(60,
                           [&] {
                             return echo.log().find("no writer yet") != std::string::npos &&
                                    topics.log().find("DDS domain " + kDomains.arg(2)) !=
                                        std::string::npos;
                           }))
        << echo.log() << topics.log();
    ::kill(echo.pid(), sig);
    ::kill(topics.pid(), sig);
    EXPECT_EQ(echo.wait(1.0), 0) << echo.log();
    EXPECT_EQ(topics.wait(1.0), 0) << topics.log();
  }
}

TEST(TopicsAndEcho, BadInputExitsWithCodeTwo) {
  std::string out, err;
  EXPECT_EQ(tomsweep("topics --domain 999", &out, &err), 2);
  EXPECT_NE(err.find("--domain must be in 0..231"), std::string::npos) << err;
  EXPECT_EQ(tomsweep("topics --seconds 0", &out, &err), 2);
  EXPECT_EQ(tomsweep("echo ''", &out, &err), 2);
  EXPECT_EQ(tomsweep("echo tomsweep/Job --count -1", &out, &err), 2);
  EXPECT_EQ(tomsweep("echo tomsweep/Job --dds-config /no/such.xml", &out, &err), 2);
  EXPECT_EQ(tomsweep("echo", &out, &err), 2);
  EXPECT_EQ(tomsweep("echo tomsweep/Job --interface lo", &out, &err), 2);
  // A misspelt tomsweep topic is refused at once instead of waited for.
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(tomsweep("echo tomsweep/Progres --timeout 5 --domain " + kDomains.arg(2) +
                         " --dds-config local",
                     &out, &err),
            2);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 10.0);
  EXPECT_NE(err.find("'tomsweep/Progres' is no tomsweep topic (they are tomsweep/Campaign, "
                     "tomsweep/Job, tomsweep/Worker, tomsweep/Progress, tomsweep/Result, "
                     "tomsweep/Dataset)"),
            std::string::npos)
      << err;
}

}  // namespace
}  // namespace tom
