// The third-party C reader (examples/c_reader, plain Cyclone + idlc) follows
// the recipe of docs/topics.md through a whole tiny campaign, and every field
// of every topic means what docs/topics.md says (DDS domain: kCReader).
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <thread>

#include "tests/workers/domains.h"
#include "tests/workers/e2e_util.h"
#include "workers/nodes/version.h"

namespace tom {
namespace {

// This file's DDS domain ids (tests/workers/domains.h).
constexpr tom::test_domains::Range kDomains = tom::test_domains::kCReader;

using json = nlohmann::json;

const std::string kReader = std::string(TOM_BINARY_DIR) + "/examples/c_reader/tomsweep_c_reader";

int64_t now_ms() {
  using namespace std::chrono;
  return duration_cast<milliseconds>(system_clock::now().time_since_epoch()).count();
}

bool is_hex(const std::string& s, size_t len = 0) {
  if (s.empty() || (len && s.size() != len)) return false;
  return s.find_first_not_of("0123456789abcdef") == std::string::npos;
}

std::string fnv1a64_hex(const std::string& bytes) {
  uint64_t h = 0xcbf29ce484222325ull;
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 0x100000001b3ull;
  }
  char b[17];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(h));
  return b;
}

std::string unhex(const std::string& hex) {
  std::string out;
  for (size_t i = 0; i + 1 < hex.size(); i += 2)
    out += static_cast<char>(std::stoi(hex.substr(i, 2), nullptr, 16));
  return out;
}

std::string hostname() {
  char b[256] = {0};
  gethostname(b, sizeof b - 1);
  return b;
}

TEST(SlowCReader, SeesEveryTopicOfATinyCampaignWithTheDocumentedMeaningOfEveryField) {
  const std::string dir = e2e::fresh_dir("c_reader");
  const std::string out = dir + "/samples.jsonl";
  const int64_t t0 = now_ms();
  // The reader first, so it sees the campaign from its start.
  std::thread reader([&] {
    e2e::sh("(CYCLONEDDS_URI=file://" + std::string(TOM_SOURCE_DIR) +
            "/deploy/cyclonedds-local.xml " + kReader + " 46 280 > " + out + " 2> " + out +
            ".stderr)");
  });
  std::this_thread::sleep_for(std::chrono::seconds(1));
  e2e::Process run({"run", e2e::kTiny, "--workers", "2", "--out", dir, "--domain", kDomains.arg(0)},
                   dir + "/run.log");
  const int rc = run.wait(280);
  reader.join();
  ASSERT_EQ(rc, 0) << run.log();
  const int64_t t1 = now_ms();

  std::map<std::string, std::vector<json>> by_topic;
  std::istringstream lines(e2e::slurp(out));
  for (std::string line; std::getline(lines, line);) {
    const json j = json::parse(line);  // every line is one JSON object
    by_topic[j["topic"]].push_back(j);
  }
  for (const char* t : {"tomsweep/Campaign", "tomsweep/Job", "tomsweep/Worker", "tomsweep/Progress",
                        "tomsweep/Result", "tomsweep/Dataset"})
    ASSERT_FALSE(by_topic[t].empty()) << "no sample of " << t;

  // Campaign
  const json& last = by_topic["tomsweep/Campaign"].back();
  const std::string campaign = last["campaign_id"];
  EXPECT_TRUE(is_hex(campaign)) << campaign;
  EXPECT_EQ(last["name"], "tiny");
  EXPECT_TRUE(is_hex(last["spec_hash"], 16)) << last;
  EXPECT_EQ(json::parse(last["spec_json"].get<std::string>())["name"], "tiny");
  for (const auto& c : by_topic["tomsweep/Campaign"]) {
    EXPECT_EQ(c["campaign_id"], campaign);
    EXPECT_EQ(c["jobs_pending"].get<int>() + c["jobs_assigned"].get<int>() +
                  c["jobs_running"].get<int>() + c["jobs_done"].get<int>() +
                  c["jobs_failed"].get<int>(),
              c["jobs_total"].get<int>())
        << c;
    EXPECT_EQ(c["started_unix_ms"], last["started_unix_ms"]);  // the first start, not "now"
  }
  EXPECT_EQ(last["state"], 1) << "CAMPAIGN_DONE";
  EXPECT_EQ(last["jobs_done"], last["jobs_total"]);
  EXPECT_EQ(last["results_duplicate"], 0);
  EXPECT_EQ(last["results_rejected"], 0);
  EXPECT_EQ(last["coordinator"], hostname() + ":" + std::to_string(run.pid()));
  EXPECT_GE(last["started_unix_ms"].get<int64_t>(), t0);
  EXPECT_LE(last["started_unix_ms"].get<int64_t>(), t1);

  // Job: the latest sample of every job.
  std::map<std::string, json> jobs;
  for (const auto& j : by_topic["tomsweep/Job"]) {
    const std::string id = j["job_id"];
    EXPECT_TRUE(is_hex(id, 16)) << j;
    EXPECT_EQ(j["campaign_id"], campaign);
    EXPECT_TRUE(j["kind"] == 0 || j["kind"] == 1) << j;
    EXPECT_TRUE(json::parse(j["descriptor_json"].get<std::string>()).is_object());
    const int state = j["state"];
    EXPECT_TRUE(state >= 0 && state <= 4) << j;
    if (state == 0) {
      EXPECT_EQ(j["worker_id"], "") << "pending: no worker";
    }
    if (state >= 1 && state <= 3) {
      EXPECT_GE(j["attempt"].get<int>(), 1) << j;
      EXPECT_NE(j["worker_id"], "") << j;
    }
    EXPECT_GT(j["lease_seconds"].get<int>(), 0);
    jobs[id] = j;
  }
  EXPECT_EQ(jobs.size(), last["jobs_total"].get<size_t>());
  for (const auto& [id, j] : jobs) EXPECT_EQ(j["state"], 3) << "JOB_DONE at the end: " << j;

  // Worker
  std::set<std::string> workers;
  for (const auto& w : by_topic["tomsweep/Worker"]) {
    workers.insert(w["worker_id"]);
    EXPECT_EQ(w["host"], hostname());
    EXPECT_GT(w["pid"].get<int>(), 0);
    EXPECT_EQ(w["roles"], json::array({0, 1}));
    EXPECT_GE(w["total_slots"].get<int>(), 1);
    EXPECT_LE(w["free_slots"].get<int>(), w["total_slots"].get<int>());
    EXPECT_EQ(w["running_job_ids"].size(),
              w["total_slots"].get<size_t>() - w["free_slots"].get<size_t>())
        << w;
    for (const auto& r : w["running_job_ids"]) EXPECT_TRUE(jobs.count(r)) << w;
    EXPECT_TRUE(w["campaign_id"] == "" || w["campaign_id"] == campaign) << w;
    EXPECT_EQ(w["domain_id"], kDomains[0]);
    EXPECT_EQ(w["version"], workers::version()) << "the release and the commit of this build";
  }
  EXPECT_EQ(workers.size(), 2u);

  // Progress
  bool trainer_steps = false, planner_steps = false;
  for (const auto& p : by_topic["tomsweep/Progress"]) {
    ASSERT_TRUE(jobs.count(p["job_id"])) << p;
    const json& job = jobs[p["job_id"]];
    EXPECT_GE(p["attempt"].get<int>(), 1);
    EXPECT_TRUE(workers.count(p["worker_id"])) << p;
    EXPECT_EQ(p["campaign_id"], campaign);
    EXPECT_LE(p["epoch"].get<int>(), p["total_epochs"].get<int>()) << p;
    EXPECT_LE(p["step"].get<uint64_t>(), p["total_steps"].get<uint64_t>()) << p;
    if (!p["accuracy"].is_null()) {
      EXPECT_GE(p["accuracy"].get<double>(), 0.0);
      EXPECT_LE(p["accuracy"].get<double>(), 1.0);
    }
    if (!p["loss"].is_null()) {
      EXPECT_GE(p["loss"].get<double>(), 0.0);
    }
    EXPECT_NE(p["message"], "");
    if (job["kind"] == 0) {
      EXPECT_EQ(p["total_epochs"], 0) << "planner jobs have no epochs";
      planner_steps |= p["total_steps"].get<uint64_t>() > 0;  // episodes
    } else if (p["message"] == "training") {
      EXPECT_EQ(p["total_epochs"], 3) << "max_epochs of tiny.toml";
      EXPECT_GT(p["total_steps"].get<uint64_t>(), 0u) << "batches: " << p;
      trainer_steps = true;
    }
  }
  EXPECT_TRUE(planner_steps);
  EXPECT_TRUE(trainer_steps);

  // Result
  std::set<std::string> with_result;
  for (const auto& r : by_topic["tomsweep/Result"]) {
    ASSERT_TRUE(jobs.count(r["job_id"])) << r;
    const json& job = jobs[r["job_id"]];
    with_result.insert(r["job_id"]);
    EXPECT_GE(r["attempt"].get<int>(), 1);
    EXPECT_TRUE(workers.count(r["worker_id"])) << r;
    EXPECT_EQ(r["campaign_id"], campaign);
    EXPECT_EQ(r["ok"], true) << r;
    EXPECT_TRUE(json::parse(r["payload_json"].get<std::string>()).is_object());
    EXPECT_EQ(r["error"], "");
    EXPECT_EQ(r["dataset_id"], job["kind"] == 0 ? r["job_id"].get<std::string>() : "") << r;
    EXPECT_GT(r["run_seconds"].get<double>(), 0.0);
  }
  EXPECT_EQ(with_result.size(), jobs.size());

  // Dataset: every chunk of every planner job's dataset; content_hash is
  // FNV-1a-64 of the whole file.
  std::map<std::string, std::map<int, std::string>> chunks;
  std::map<std::string, json> dataset_head;
  for (const auto& d : by_topic["tomsweep/Dataset"]) {
    const std::string id = d["dataset_id"];
    ASSERT_TRUE(jobs.count(id)) << "dataset id is its planner job's id";
    EXPECT_EQ(jobs[id]["kind"], 0);
    EXPECT_EQ(d["campaign_id"], campaign);
    EXPECT_LT(d["chunk_index"].get<int>(), d["total_chunks"].get<int>());
    EXPECT_EQ(d["chunk_size"].get<size_t>() * 2, d["chunk_hex"].get<std::string>().size());
    chunks[id][d["chunk_index"]] = unhex(d["chunk_hex"]);
    dataset_head[id] = d;
  }
  EXPECT_FALSE(chunks.empty());
  for (const auto& [id, parts] : chunks) {
    const json& d = dataset_head[id];
    ASSERT_EQ(parts.size(), d["total_chunks"].get<size_t>()) << id;
    std::string all;
    for (const auto& [i, bytes] : parts) all += bytes;
    EXPECT_EQ(all.size(), d["total_bytes"].get<size_t>()) << id;
    EXPECT_EQ(d["content_hash"], fnv1a64_hex(all)) << id;
  }
}

}  // namespace
}  // namespace tom
