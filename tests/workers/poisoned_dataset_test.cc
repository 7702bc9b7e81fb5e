// Content-addressed inputs (docs/security.md): a participant posing as a
// worker publishes forged tomsweep/Dataset chunks under the ids of a
// campaign's real datasets, before the planners run and again after their
// results are committed. Real coordinator and worker processes on loopback
// (the open domain: the forger is named by its participant GUID); the
// victim is a train-only worker. No trainer may use the forged bytes: the
// committed results equal an honest run's, and the forger is logged. Then the
// victim restarts with forged files in its cache (one under a forged hash,
// one under the real hash's name) and must discard both and fetch again.
#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "coordinator/campaign/campaign.h"
#include "coordinator/campaign/jobs.h"
#include "coordinator/ledger/ledger.h"
#include "sim/dataset.h"
#include "tests/support/fake_worker.h"
#include "tests/workers/domains.h"
#include "tests/workers/e2e_util.h"
#include "tests/workers/forged_dataset.h"
#include "workers/dds/dds.h"
#include "workers/nodes/dataset_cache.h"
#include "workers/protocol/protocol.h"

namespace tom {
namespace {

// This file's DDS domain ids (tests/workers/domains.h).
constexpr tom::test_domains::Range kDomains = tom::test_domains::kPoisonedDataset;

using e2e::eventually;
using e2e::Process;
using nlohmann::json;
namespace fs = std::filesystem;

using e2e::forged_dataset;
using e2e::results_of;

bool planners_done(const std::string& db) {
  if (!fs::exists(db)) return false;
  try {
    auto ledger = coord::Ledger::open_existing(db);
    int done = 0, plans = 0;
    for (const auto& j : ledger->jobs())
      if (j.kind == coord::JobKind::kPlan) {
        ++plans;
        done += j.state == coord::JobState::kDone;
      }
    return plans > 0 && done == plans;
  } catch (const std::exception&) {
    return false;
  }
}

// The forger: a participant announcing itself as worker "evil" (no slots, so
// it is never handed a job) that writes forged chunks for real dataset ids.
class Forger {
 public:
  explicit Forger(uint32_t domain)
      : me_(domain, "evil"),
        topic_(me_.participant),
        writer_(me_.participant, topic_, protocol::qos::dataset()) {
    me_.me.total_slots = me_.me.free_slots = 0;
    me_.announce();
  }

  // Writes `bytes` as dataset `id` of `campaign`, claiming `hash` (by default
  // their own hash, so the chunks are self-consistent).
  void publish(const std::string& campaign, const std::string& id,
               const std::vector<uint8_t>& bytes, std::string hash = "") {
    e2e::publish_dataset(writer_, campaign, id, bytes, hash);
  }
  std::string guid() const { return dds::to_hex(me_.participant.guid()); }

 private:
  test::FakeWorker me_;
  dds::Topic<protocol::Dataset> topic_;
  dds::Writer<protocol::Dataset> writer_;
};

struct TestCampaign {
  std::string campaign_file;
  std::string campaign_id;  // the spec hash, known from the honest run's ledger
  std::vector<coord::Job> planners;
  std::map<std::string, std::vector<uint8_t>> forged;  // by dataset id
};

TestCampaign setup(const std::string& dir) {
  TestCampaign s;
  s.campaign_file = e2e::write_poison_campaign(dir);
  const coord::Campaign c = coord::load_campaign(s.campaign_file);
  for (const coord::Job& j : coord::expand_jobs(c))
    if (j.kind == coord::JobKind::kPlan) {
      s.planners.push_back(j);
      s.forged[j.id] = forged_dataset(j);
    }
  return s;
}

std::vector<std::string> worker_args(uint32_t domain, const std::string& cache,
                                     const std::string& roles, const std::string& id) {
  return {"worker",
          "--domain",
          std::to_string(domain),
          "--dds-config",
          "local",
          "--slots",
          "1",
          "--cache",
          cache,
          "--roles",
          roles,
          "--id",
          id};
}

// An honest run of the campaign: its committed results; sets s.campaign_id.
std::map<std::string, json> honest_run(TestCampaign& s, const std::string& dir, uint32_t domain) {
  const std::string db = dir + "/honest.sqlite";
  Process coord(e2e::coordinator_args(db, std::to_string(domain), s.campaign_file, "20"),
                dir + "/honest-coord.log");
  Process planner(worker_args(domain, dir + "/honest-p", "plan", "p"), dir + "/honest-p.log");
  Process trainer(worker_args(domain, dir + "/honest-t", "train", "t"), dir + "/honest-t.log");
  EXPECT_EQ(coord.wait(300), 0) << coord.log();
  s.campaign_id = coord::Ledger::open_existing(db)->spec_hash();
  return results_of(db);
}

// A run with the forger publishing before the planners and after their
// results are committed; the victim's cache is `victim_cache`. Returns the
// committed results; `victim_log` gets the victim's log.
std::map<std::string, json> forged_run(const TestCampaign& s, const std::string& dir,
                                       uint32_t domain, const std::string& name,
                                       const std::string& victim_cache, std::string* victim_log,
                                       std::string* coord_log, std::string* forger_guid) {
  const std::string db = dir + "/" + name + ".sqlite";
  Forger evil(domain);
  *forger_guid = evil.guid();
  for (const auto& [id, bytes] : s.forged) evil.publish(s.campaign_id, id, bytes);  // before
  Process coord(e2e::coordinator_args(db, std::to_string(domain), s.campaign_file, "20"),
                dir + "/" + name + "-coord.log");
  Process victim(worker_args(domain, victim_cache, "train", "victim"),
                 dir + "/" + name + "-victim.log");
  Process planner(worker_args(domain, dir + "/" + name + "-p", "plan", "p"),
                  dir + "/" + name + "-p.log");
  EXPECT_TRUE(eventually(240, [&] { return planners_done(db); })) << coord.log();
  // After: self-consistent forgeries again, and forged bytes claiming the
  // committed hash.
  auto ledger = coord::Ledger::open_existing(db);
  for (const auto& [id, bytes] : s.forged) {
    evil.publish(s.campaign_id, id, bytes);
    const auto info = ledger->dataset_info(id);
    if (info) evil.publish(s.campaign_id, id, bytes, info->content_hash);
  }
  ledger.reset();
  EXPECT_EQ(coord.wait(300), 0) << coord.log();
  *victim_log = victim.log();
  *coord_log = coord.log();
  return results_of(db);
}

void expect_same_results(const std::map<std::string, json>& honest,
                         const std::map<std::string, json>& got, const std::string& what) {
  ASSERT_EQ(got.size(), honest.size()) << what;
  for (const auto& [job, payload] : honest) {
    ASSERT_TRUE(got.count(job)) << what << ": no result of " << job;
    EXPECT_EQ(got.at(job).dump(), payload.dump())
        << what << ": job " << job << " differs: " << json::diff(payload, got.at(job)).dump();
  }
}

TEST(PoisonedDataset, AForgedDatasetBeforeAndAfterThePlannerIsNeverTrainedOnEvenAfterARestart) {
  const std::string dir = e2e::fresh_dir("poison");
  TestCampaign s = setup(dir);
  ASSERT_EQ(s.planners.size(), 2u);
  const std::map<std::string, json> honest = honest_run(s, dir, kDomains[0]);
  ASSERT_EQ(honest.size(), 3u);

  // 1. Forged chunks before and after the planners.
  const std::string cache = dir + "/victim-cache";
  std::string victim_log, coord_log, forger;
  const auto attacked =
      forged_run(s, dir, kDomains[1], "attacked", cache, &victim_log, &coord_log, &forger);
  expect_same_results(honest, attacked, "attacked run");
  EXPECT_NE(victim_log.find("rejected chunks of dataset"), std::string::npos) << victim_log;
  EXPECT_NE(victim_log.find("sent by participant " + forger), std::string::npos) << victim_log;
  EXPECT_NE(coord_log.find("rejected sample"), std::string::npos) << coord_log;
  // The victim's cache holds the committed datasets only.
  for (const coord::Job& p : s.planners)
    for (const auto& e : fs::directory_iterator(cache + "/datasets"))
      EXPECT_EQ(
          e.path().filename().string().find(p.id + "-" + workers::content_hash(s.forged.at(p.id))),
          std::string::npos)
          << e.path();

  // 2. The victim restarts with forged files in its cache: one under the
  // forged hash, and forged bytes under the real hash's name.
  size_t planted = 0;
  for (const coord::Job& p : s.planners) {
    const std::vector<uint8_t>& bytes = s.forged.at(p.id);
    std::ofstream(cache + "/datasets/" + p.id + "-" + workers::content_hash(bytes) + ".tsds",
                  std::ios::binary)
        .write(reinterpret_cast<const char*>(bytes.data()), static_cast<long>(bytes.size()));
    for (const auto& e : fs::directory_iterator(cache + "/datasets")) {
      const std::string name = e.path().filename().string();
      if (name.rfind(p.id + "-", 0) != 0 || e.path().extension() != ".tsds") continue;
      if (name == p.id + "-" + workers::content_hash(bytes) + ".tsds") continue;
      std::ofstream(e.path(), std::ios::binary | std::ios::trunc)
          .write(reinterpret_cast<const char*>(bytes.data()), static_cast<long>(bytes.size()));
      ++planted;
    }
  }
  EXPECT_EQ(planted, s.planners.size());
  std::string restart_log, restart_coord;
  const auto restarted =
      forged_run(s, dir, kDomains[2], "restarted", cache, &restart_log, &restart_coord, &forger);
  expect_same_results(honest, restarted, "after the restart");
  EXPECT_NE(restart_log.find("discarded a copy of dataset"), std::string::npos) << restart_log;
  EXPECT_NE(restart_log.find("fetching datasets again"), std::string::npos) << restart_log;
  EXPECT_NE(restart_log.find("sent by participant " + forger), std::string::npos) << restart_log;
}

}  // namespace
}  // namespace tom
