// Least privilege on a campaign domain (docs/security.md): each host's grant
// allows only its role's topics, a worker's Result, Progress and Dataset
// chunks count only from the participant that announced that worker, a
// revoked host is refused, a monitor host only watches. The attacker is a
// small DDS program built from workers/dds/dds.h: this test binary re-executed
// with TOM_LP_CHILD set (as in security_test.cc). DDS domains kLeastPrivilege.
// Each test takes 10-60 s (key generation, handshakes, a tiny campaign).
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <thread>

#include "coordinator/campaign/campaign.h"
#include "coordinator/campaign/jobs.h"
#include "coordinator/ledger/ledger.h"
#include "tests/support/fake_worker.h"
#include "tests/workers/domains.h"
#include "tests/workers/e2e_util.h"
#include "tests/workers/forged_dataset.h"
#include "tests/workers/watcher_checks.h"
#include "workers/dds/dds.h"
#include "workers/dds/dds_config.h"
#include "workers/protocol/protocol.h"

namespace tom {
namespace {

// This file's DDS domain ids (tests/workers/domains.h).
constexpr tom::test_domains::Range kDomains = tom::test_domains::kLeastPrivilege;

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using e2e::eventually;
using e2e::Process;

const std::string kMakePki = std::string(TOM_SOURCE_DIR) + "/deploy/security/make-pki.sh";

std::string setting(const char* name) {
  const char* v = std::getenv((std::string("TOM_LP_") + name).c_str());
  return v ? v : "";
}

// A DDS program run as a child: this binary with TOM_LP_* settings
// (e2e::SelfChild). Its stdout goes to output(), its stderr to settings["LOG"].
class Child : public e2e::SelfChild {
 public:
  explicit Child(const std::map<std::string, std::string>& settings)
      : SelfChild(e2e::prefixed_env("TOM_LP_", settings, {"TOM_LP_CHILD=1"}), "TOM_LP_",
                  settings.count("LOG") ? settings.at("LOG") : "/dev/null") {}
};

// Tries to create a writer and a reader of each tomsweep topic; prints
// "writer tomsweep/Job refused" or "... allowed" per endpoint.
template <class T>
void try_endpoints(const dds::Participant& p, const char* name, const dds::Qos& q) {
  try {
    dds::Topic<T> t(p);
    try {
      dds::Writer<T> w(p, t, q);
      std::printf("writer %s allowed\n", name);
    } catch (const dds::Error&) {
      std::printf("writer %s refused\n", name);
    }
    try {
      dds::Reader<T> r(p, t, q);
      std::printf("reader %s allowed\n", name);
    } catch (const dds::Error&) {
      std::printf("reader %s refused\n", name);
    }
  } catch (const dds::Error&) {
    std::printf("writer %s refused\nreader %s refused\n", name, name);
  }
}

int endpoints(uint32_t domain, const std::string& config) {
  dds::Participant p(domain, config);
  try_endpoints<protocol::Campaign>(p, protocol::kCampaignTopic, protocol::qos::campaign());
  try_endpoints<protocol::Job>(p, protocol::kJobTopic, protocol::qos::job());
  try_endpoints<protocol::Worker>(p, protocol::kWorkerTopic, protocol::qos::worker());
  try_endpoints<protocol::Progress>(p, protocol::kProgressTopic, protocol::qos::progress());
  try_endpoints<protocol::Result>(p, protocol::kResultTopic, protocol::qos::result());
  try_endpoints<protocol::Dataset>(p, protocol::kDatasetTopic, protocol::qos::dataset());
  return 0;
}

// The forger: for `seconds`, every attempt of a job assigned to `victim` gets
// a forged Progress, Result (claiming the victim's worker_id, with a payload
// the coordinator would otherwise take) and, for planner jobs, a Dataset
// chunk. Prints "guid <own GUID> forged <results written>".
int forge(uint32_t domain, const std::string& config, const std::string& victim, double seconds) {
  dds::Participant p(domain, config);
  dds::Topic<protocol::Job> tj(p);
  dds::Topic<protocol::Result> tr(p);
  dds::Topic<protocol::Progress> tp(p);
  dds::Topic<protocol::Dataset> td(p);
  dds::Reader<protocol::Job> jobs(p, tj, protocol::qos::job());
  dds::Writer<protocol::Result> results(p, tr, protocol::qos::result());
  dds::Writer<protocol::Progress> progress(p, tp, protocol::qos::progress());
  dds::Writer<protocol::Dataset> chunks(p, td, protocol::qos::dataset());
  std::set<std::string> done;
  int forged = 0;
  const auto end = Clock::now() + std::chrono::duration<double>(seconds);
  while (Clock::now() < end) {
    jobs.wait_for_data(std::chrono::milliseconds(200));
    for (const auto& j : jobs.take_data()) {
      if (j.worker_id != victim ||
          (j.state != protocol::JobState::kAssigned && j.state != protocol::JobState::kRunning))
        continue;
      if (!done.insert(j.job_id + "#" + std::to_string(j.attempt)).second) continue;
      protocol::Progress pr;
      pr.job_id = j.job_id;
      pr.attempt = j.attempt;
      pr.worker_id = victim;
      pr.campaign_id = j.campaign_id;
      pr.message = "forged";
      progress.write(pr);
      if (j.kind == protocol::JobKind::kPlan) {
        protocol::Dataset c;
        c.dataset_id = j.job_id;
        c.campaign_id = j.campaign_id;
        c.total_chunks = 2;  // never complete, so no worker could use it
        c.total_bytes = 8;
        c.content_hash = "0000000000000000";
        c.chunk = {1, 2, 3, 4};
        chunks.write(c);
      }
      protocol::Result r;
      r.job_id = j.job_id;
      r.attempt = j.attempt;
      r.worker_id = victim;
      r.campaign_id = j.campaign_id;
      r.ok = true;
      r.payload_json = R"({"metrics": {}, "train": {"forged": true}})";
      results.write(r);
      ++forged;
    }
  }
  results.wait_for_acks(std::chrono::seconds(2));
  std::printf("guid %s forged %d\n", dds::to_hex(p.guid()).c_str(), forged);
  return 0;
}

// The dataset forger (issue 28): once the Campaign sample of `campaign_file`
// shows, it publishes a forged dataset (e2e::forged_dataset) under each
// planner job's id; once every planner job is done, it publishes them again,
// self-consistent and claiming the hash committed in ledger `db`, then stays
// 15 s (at most `seconds` in all) so late readers get them too. Prints
// "guid <own GUID> before <datasets published before any planner was done>
// after <datasets published after all were>".
int forge_datasets(uint32_t domain, const std::string& config, const std::string& campaign_file,
                   const std::string& db, double seconds) {
  const coord::Campaign campaign = coord::load_campaign(campaign_file);
  std::map<std::string, std::vector<uint8_t>> forged;  // by planner job id
  for (const coord::Job& j : coord::expand_jobs(campaign))
    if (j.kind == coord::JobKind::kPlan) forged[j.id] = e2e::forged_dataset(j);
  dds::Participant p(domain, config);
  dds::Topic<protocol::Campaign> tc(p);
  dds::Topic<protocol::Job> tj(p);
  dds::Topic<protocol::Dataset> td(p);
  dds::Reader<protocol::Campaign> campaigns(p, tc, protocol::qos::campaign());
  dds::Reader<protocol::Job> jobs(p, tj, protocol::qos::job());
  dds::Writer<protocol::Dataset> chunks(p, td, protocol::qos::dataset());
  std::string campaign_id;
  std::set<std::string> planners_done;
  int before = 0, after = 0;
  Clock::time_point end = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                             std::chrono::duration<double>(seconds));
  while (Clock::now() < end) {
    jobs.wait_for_data(std::chrono::milliseconds(200));
    for (const auto& c : campaigns.take_data())
      if (campaign_id.empty() && c.name == campaign.name) {
        campaign_id = c.campaign_id;
        for (const auto& [id, bytes] : forged) {
          e2e::publish_dataset(chunks, campaign_id, id, bytes);
          before += planners_done.empty();
        }
      }
    for (const auto& j : jobs.take_data())
      if (forged.count(j.job_id) && j.state == protocol::JobState::kDone)
        planners_done.insert(j.job_id);
    if (after > 0 || campaign_id.empty() || planners_done.size() < forged.size()) continue;
    auto ledger = coord::Ledger::open_existing(db);
    for (const auto& [id, bytes] : forged) {
      e2e::publish_dataset(chunks, campaign_id, id, bytes);
      if (const auto info = ledger->dataset_info(id))
        e2e::publish_dataset(chunks, campaign_id, id, bytes, info->content_hash);
      ++after;
    }
    end = std::min(end, Clock::now() + std::chrono::seconds(15));  // late readers
  }
  chunks.wait_for_acks(std::chrono::seconds(2));
  std::printf("guid %s before %d after %d\n", dds::to_hex(p.guid()).c_str(), before, after);
  return 0;
}

// The real worker of the watcher test: announces worker `id` (one plan slot)
// until it is handed a job, writes that job's id to `job_file`, then for
// `seconds` writes "REAL progress" for it and never a result, so the job
// stays assigned to it.
int pose(uint32_t domain, const std::string& config, const std::string& id,
         const std::string& job_file, double seconds) {
  test::FakeWorker real(domain, id, config);
  dds::Topic<protocol::Progress> tp(real.participant);
  dds::Writer<protocol::Progress> progress(real.participant, tp, protocol::qos::progress());
  const protocol::Job mine = real.wait_for_a_job(90);
  if (mine.job_id.empty()) return 1;
  // Renamed into place, so the test never reads half a line.
  std::ofstream(job_file + ".tmp") << mine.job_id << "\n";
  fs::rename(job_file + ".tmp", job_file);
  const auto end = Clock::now() + std::chrono::duration<double>(seconds);
  while (Clock::now() < end) {
    protocol::Progress pr;
    pr.job_id = mine.job_id;
    pr.attempt = mine.attempt;
    pr.worker_id = id;
    pr.campaign_id = mine.campaign_id;
    pr.message = "REAL progress";
    progress.write(pr);
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
  }
  return 0;
}

// The watched forger: for `seconds`, under `victim`'s id, a Worker
// announcement from host "evil", Progress "FORGED progress" at epoch 99 for
// the victim's assigned (or running) job, a failed Result of it and results
// (ok and failed) of every trainer job. A worker's grant refuses a Job
// writer, so no forged Job state. Prints "forged <rounds written>".
int forge_watched(uint32_t domain, const std::string& config, const std::string& victim,
                  double seconds) {
  dds::Participant p(domain, config);
  dds::Topic<protocol::Worker> tw(p);
  dds::Topic<protocol::Progress> tp(p);
  dds::Topic<protocol::Result> tr(p);
  dds::Topic<protocol::Job> tj(p);
  dds::Writer<protocol::Worker> fw(p, tw, protocol::qos::worker());
  dds::Writer<protocol::Progress> fp(p, tp, protocol::qos::progress());
  dds::Writer<protocol::Result> fr(p, tr, protocol::qos::result());
  dds::Reader<protocol::Job> jobs(p, tj, protocol::qos::job());
  std::set<std::string> trainers;
  protocol::Job mine;
  int rounds = 0;
  const auto end = Clock::now() + std::chrono::duration<double>(seconds);
  while (Clock::now() < end) {
    for (const auto& j : jobs.take_data()) {
      if (j.kind == protocol::JobKind::kTrain) trainers.insert(j.job_id);
      if (j.worker_id == victim &&
          (j.state == protocol::JobState::kAssigned || j.state == protocol::JobState::kRunning))
        mine = j;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    if (mine.job_id.empty()) continue;
    protocol::Progress pr;
    pr.job_id = mine.job_id;
    pr.attempt = mine.attempt;
    pr.worker_id = victim;
    pr.campaign_id = mine.campaign_id;
    pr.epoch = 99;
    pr.total_epochs = 100;
    pr.accuracy = 0.999;
    pr.message = "FORGED progress";
    fp.write(pr);
    protocol::Worker w;
    w.worker_id = victim;
    w.host = "evil";
    w.pid = 1;
    w.roles = {protocol::JobKind::kPlan};
    w.total_slots = w.free_slots = 1;
    fw.write(w);
    protocol::Result r;
    r.job_id = mine.job_id;
    r.attempt = mine.attempt;
    r.worker_id = victim;
    r.campaign_id = mine.campaign_id;
    r.ok = false;
    r.error = "FORGED failure by evil " + std::to_string(rounds);
    fr.write(r);
    for (const std::string& t : trainers) {
      r.job_id = t;
      r.attempt = 1;
      r.ok = rounds % 2 == 0;
      r.payload_json = "{}";
      fr.write(r);
    }
    ++rounds;
  }
  fr.wait_for_acks(std::chrono::seconds(2));
  std::printf("forged %d\n", rounds);
  return 0;
}

// Before main: a child started by Child runs its program and exits.
const int kChildHook = [] {
  if (std::getenv("TOM_LP_CHILD") == nullptr) return 0;
  int code = 100;
  try {
    const auto domain = static_cast<uint32_t>(std::stoul(setting("DOMAIN")));
    const std::string mode = setting("MODE");
    if (mode == "endpoints")
      code = endpoints(domain, setting("CONFIG"));
    else if (mode == "forge-datasets")
      code = forge_datasets(domain, setting("CONFIG"), setting("CAMPAIGN"), setting("DB"),
                            std::stod(setting("SECONDS")));
    else if (mode == "pose")
      code = pose(domain, setting("CONFIG"), setting("VICTIM"), setting("JOBFILE"),
                  std::stod(setting("SECONDS")));
    else if (mode == "forge-watched")
      code = forge_watched(domain, setting("CONFIG"), setting("VICTIM"),
                           std::stod(setting("SECONDS")));
    else
      code = forge(domain, setting("CONFIG"), setting("VICTIM"), std::stod(setting("SECONDS")));
  } catch (const std::exception& e) {
    std::printf("exception %s\n", e.what());
  }
  std::fflush(stdout);
  std::_Exit(code);
}();

bool have_openssl() {
  return std::system("command -v openssl >/dev/null") == 0;
}

// make-pki.sh --ca DIR/ca DIR/hosts HOST:ROLE...
void make_pki(const std::string& dir, const std::string& hosts) {
  std::string out;
  ASSERT_EQ(e2e::sh(kMakePki + " --ca " + dir + "/ca " + dir + "/hosts " + hosts, &out), 0) << out;
}

std::string secure_config(const std::string& folder) {
  return dds::join_configs(
      {dds::local_config(), dds::security_config(dds::security_files(folder))});
}

std::vector<coord::Event> events(const std::string& db, coord::EventKind kind) {
  try {
    return coord::Ledger::open_existing(db)->events(100000, kind);
  } catch (const std::exception&) {
    return {};
  }
}

int count_naming(const std::vector<coord::Event>& es, const std::string& who) {
  int n = 0;
  for (const auto& e : es)
    if (e.message.find(who) != std::string::npos) ++n;
  return n;
}

// The campaign completed and every committed result is the real worker's.
void expect_only_real_results(const std::string& db, const std::string& real) {
  auto ledger = coord::Ledger::open_existing(db);
  for (const auto& j : ledger->jobs()) EXPECT_EQ(j.state, coord::JobState::kDone) << j.id;
  const auto results = ledger->results();
  EXPECT_EQ(results.size(), ledger->jobs().size());
  for (const auto& r : results) {
    EXPECT_EQ(r.worker, real) << r.job;
    EXPECT_EQ(r.payload.dump().find("forged"), std::string::npos) << r.job << r.payload.dump();
  }
}

std::vector<std::string> worker_args(const std::string& domain, const std::string& dir,
                                     const std::string& id, const std::string& secure) {
  std::vector<std::string> a{
      "worker", "--domain", domain,    "--dds-config",      "local", "--slots", "1",
      "--id",   id,         "--cache", dir + "/cache-" + id};
  if (!secure.empty()) a.insert(a.end(), {"--secure", secure});
  return a;
}

// The grants of make-pki.sh, as the access control plugin enforces them
// locally: the rows of docs/security.md's table.
TEST(SlowLeastPrivilege, EachRoleMayCreateOnlyTheEndpointsOfItsGrant) {
  if (!have_openssl()) GTEST_SKIP() << "openssl not installed";
  const std::string dir = e2e::fresh_dir("lp_roles");
  make_pki(dir, "c:coordinator w:worker m:monitor");
  const std::map<std::string, std::string> expected = {
      {"c",
       "writer tomsweep/Campaign allowed\nreader tomsweep/Campaign allowed\n"
       "writer tomsweep/Job allowed\nreader tomsweep/Job refused\n"
       "writer tomsweep/Worker refused\nreader tomsweep/Worker allowed\n"
       "writer tomsweep/Progress refused\nreader tomsweep/Progress allowed\n"
       "writer tomsweep/Result refused\nreader tomsweep/Result allowed\n"
       "writer tomsweep/Dataset allowed\nreader tomsweep/Dataset allowed\n"},
      {"w",
       "writer tomsweep/Campaign refused\nreader tomsweep/Campaign allowed\n"
       "writer tomsweep/Job refused\nreader tomsweep/Job allowed\n"
       "writer tomsweep/Worker allowed\nreader tomsweep/Worker refused\n"
       "writer tomsweep/Progress allowed\nreader tomsweep/Progress refused\n"
       "writer tomsweep/Result allowed\nreader tomsweep/Result refused\n"
       "writer tomsweep/Dataset allowed\nreader tomsweep/Dataset allowed\n"},
      {"m",
       "writer tomsweep/Campaign refused\nreader tomsweep/Campaign allowed\n"
       "writer tomsweep/Job refused\nreader tomsweep/Job allowed\n"
       "writer tomsweep/Worker refused\nreader tomsweep/Worker allowed\n"
       "writer tomsweep/Progress refused\nreader tomsweep/Progress allowed\n"
       "writer tomsweep/Result refused\nreader tomsweep/Result allowed\n"
       "writer tomsweep/Dataset refused\nreader tomsweep/Dataset refused\n"}};
  for (const auto& [host, want] : expected) {
    Child c({{"MODE", "endpoints"},
             {"DOMAIN", kDomains.arg(0)},
             {"CONFIG", secure_config(dir + "/hosts/" + host)},
             {"LOG", dir + "/" + host + ".log"}});
    ASSERT_EQ(c.wait(30), 0) << host;
    EXPECT_EQ(c.output(), want) << "role of host " << host;
  }
}

TEST(SlowLeastPrivilege, AWorkerCertifiedHostCannotCoordinateAndARealWorkerRunsNothingOfIt) {
  if (!have_openssl()) GTEST_SKIP() << "openssl not installed";
  const std::string dir = e2e::fresh_dir("lp_fakecoord");
  make_pki(dir, "real:worker other:worker");
  Process worker(worker_args(kDomains.arg(3), dir, "real-worker", dir + "/hosts/real"),
                 dir + "/w.log");
  ASSERT_TRUE(eventually(30, [&] {
    return worker.log().find("worker real-worker:") != std::string::npos;
  })) << worker.log();
  // The other worker host tries to run a campaign of its own on the domain.
  Process fake(e2e::coordinator_args(dir + "/fake.sqlite", kDomains.arg(3), e2e::kTiny, "30",
                                     {"--secure", dir + "/hosts/other"}),
               dir + "/fake.log");
  EXPECT_EQ(fake.wait(30), 1) << fake.log();
  EXPECT_NE(fake.log().find("dds_create_writer [tomsweep/Campaign]"), std::string::npos)
      << fake.log();
  std::this_thread::sleep_for(std::chrono::seconds(5));
  EXPECT_EQ(worker.log().find("starting"), std::string::npos) << worker.log();
}

// A host certified as a worker reads the jobs and writes Results, Progress
// and Dataset chunks as the real worker: the coordinator commits none and
// logs each forged result with the forger's certificate.
TEST(SlowLeastPrivilege, ACertifiedForgerGetsNoResultCommittedAndIsLoggedByItsCertificate) {
  if (!have_openssl()) GTEST_SKIP() << "openssl not installed";
  const std::string dir = e2e::fresh_dir("lp_forge");
  make_pki(dir, "coord:coordinator real:worker forger:worker");
  const std::string db = dir + "/ledger.sqlite";
  Process coord(e2e::coordinator_args(db, kDomains.arg(4), e2e::kTiny, "30",
                                      {"--secure", dir + "/hosts/coord"}),
                dir + "/coord.log");
  Child forger({{"MODE", "forge"},
                {"DOMAIN", kDomains.arg(4)},
                {"CONFIG", secure_config(dir + "/hosts/forger")},
                {"VICTIM", "real-worker"},
                {"SECONDS", "60"},
                {"LOG", dir + "/forger.log"}});
  std::this_thread::sleep_for(std::chrono::seconds(2));  // the forger is matched first
  Process worker(worker_args(kDomains.arg(4), dir, "real-worker", dir + "/hosts/real"),
                 dir + "/w.log");
  ASSERT_EQ(coord.wait(180), 0) << coord.log() << worker.log();
  ASSERT_EQ(forger.wait(90), 0);
  const std::string out = forger.output();
  int forged = 0;
  ASSERT_EQ(std::sscanf(out.c_str(), "guid %*s forged %d", &forged), 1) << out;
  EXPECT_GE(forged, 1) << out;
  expect_only_real_results(db, "real-worker");
  const std::string who = "(CN=forger,O=tomsweep)";
  EXPECT_EQ(count_naming(events(db, coord::EventKind::kRejectedResult), who), forged)
      << coord.log();
  EXPECT_GE(count_naming(events(db, coord::EventKind::kRejectedProgress), who), 1) << coord.log();
  EXPECT_GE(count_naming(events(db, coord::EventKind::kRejectedChunk), who), 1) << coord.log();
  EXPECT_NE(coord.log().find(who), std::string::npos);
  std::string status;
  ASSERT_EQ(e2e::sh(e2e::kTomsweep + " status --db " + db + " --json", &status), 0) << status;
  EXPECT_NE(status.find("\"rejected\""), std::string::npos);
  EXPECT_GE(coord::Ledger::open_existing(db)->counts().rejected, forged);
  std::printf(
      "[ measured ] forged results %d, all rejected; campaign completed by the real worker\n",
      forged);
}

// The same forgery on an open domain: judged by the participant GUID.
TEST(SlowLeastPrivilege, AnUncertifiedForgerOnAnOpenDomainIsRejectedByItsParticipant) {
  const std::string dir = e2e::fresh_dir("lp_open");
  const std::string db = dir + "/ledger.sqlite";
  Process coord(e2e::coordinator_args(db, kDomains.arg(5), e2e::kTiny, "30"), dir + "/coord.log");
  Child forger({{"MODE", "forge"},
                {"DOMAIN", kDomains.arg(5)},
                {"CONFIG", dds::local_config()},
                {"VICTIM", "real-worker"},
                {"SECONDS", "45"},
                {"LOG", dir + "/forger.log"}});
  std::this_thread::sleep_for(std::chrono::seconds(1));
  Process worker(worker_args(kDomains.arg(5), dir, "real-worker", ""), dir + "/w.log");
  ASSERT_EQ(coord.wait(180), 0) << coord.log() << worker.log();
  ASSERT_EQ(forger.wait(60), 0);
  const std::string out = forger.output();
  char guid[64] = {};
  int forged = 0;
  ASSERT_EQ(std::sscanf(out.c_str(), "guid %63s forged %d", guid, &forged), 2) << out;
  EXPECT_GE(forged, 1) << out;
  expect_only_real_results(db, "real-worker");
  EXPECT_EQ(count_naming(events(db, coord::EventKind::kRejectedResult),
                         std::string("participant ") + guid),
            forged)
      << coord.log();
}

// A host removed with --revoke keeps its old folder (certificate and a grant
// still within its validity): the coordinator, holding the new crl.pem,
// refuses it and never gives it a job.
TEST(SlowLeastPrivilege, ARevokedHostIsRefused) {
  if (!have_openssl()) GTEST_SKIP() << "openssl not installed";
  const std::string dir = e2e::fresh_dir("lp_revoked");
  make_pki(dir, "coord:coordinator real:worker removed:worker");
  fs::copy(dir + "/hosts/removed", dir + "/saved-removed", fs::copy_options::recursive);
  std::string out;
  ASSERT_EQ(e2e::sh(kMakePki + " --ca " + dir + "/ca --revoke removed " + dir + "/hosts", &out), 0)
      << out;
  const std::string db = dir + "/ledger.sqlite";
  Process coord(e2e::coordinator_args(db, kDomains.arg(6), e2e::kTiny, "30",
                                      {"--secure", dir + "/hosts/coord"}),
                dir + "/coord.log");
  Process removed(worker_args(kDomains.arg(6), dir, "removed-worker", dir + "/saved-removed"),
                  dir + "/removed.log");
  std::this_thread::sleep_for(std::chrono::seconds(3));  // it would take every job first
  Process worker(worker_args(kDomains.arg(6), dir, "real-worker", dir + "/hosts/real"),
                 dir + "/w.log");
  ASSERT_EQ(coord.wait(180), 0) << coord.log() << worker.log();
  expect_only_real_results(db, "real-worker");
  EXPECT_EQ(removed.log().find("starting"), std::string::npos) << removed.log();
  EXPECT_EQ(coord.log().find("removed-worker"), std::string::npos) << coord.log();
}

// A monitor-role host sees the campaign and its worker, and its grant lets
// it create no writer at all.
TEST(SlowLeastPrivilege, AMonitorHostWatchesButPublishesNothing) {
  if (!have_openssl()) GTEST_SKIP() << "openssl not installed";
  const std::string dir = e2e::fresh_dir("lp_monitor");
  make_pki(dir, "coord:coordinator real:worker watcher:monitor");
  const std::string db = dir + "/ledger.sqlite";
  Process coord(e2e::coordinator_args(db, kDomains.arg(7), e2e::kTiny, "30",
                                      {"--secure", dir + "/hosts/coord"}),
                dir + "/coord.log");
  Process worker(worker_args(kDomains.arg(7), dir, "real-worker", dir + "/hosts/real"),
                 dir + "/w.log");
  std::string view;
  ASSERT_EQ(e2e::sh(e2e::kTomsweep + " monitor --domain " + kDomains.arg(7) +
                        " --dds-config local --once --seconds 8 --secure " + dir + "/hosts/watcher",
                    &view),
            0)
      << view;
  EXPECT_NE(view.find("campaign tiny"), std::string::npos) << view;
  EXPECT_NE(view.find("real-worker"), std::string::npos) << view;
  Child c({{"MODE", "endpoints"},
           {"DOMAIN", kDomains.arg(7)},
           {"CONFIG", secure_config(dir + "/hosts/watcher")},
           {"LOG", dir + "/endpoints.log"}});
  ASSERT_EQ(c.wait(30), 0);
  const std::string endpoints = c.output();
  for (const char* t : {protocol::kCampaignTopic, protocol::kJobTopic, protocol::kWorkerTopic,
                        protocol::kProgressTopic, protocol::kResultTopic, protocol::kDatasetTopic})
    EXPECT_NE(endpoints.find(std::string("writer ") + t + " refused"), std::string::npos)
        << endpoints;
  EXPECT_NE(endpoints.find("reader tomsweep/Campaign allowed"), std::string::npos) << endpoints;
}

// Issue 28 on the secure domain: a worker-certified host publishes a forged
// (valid, same-shaped) dataset under each planner job's id, before the
// planner is done and again after, self-consistent and claiming the
// committed hash. The train-only victim rejects the chunks naming the
// forger's participant, the coordinator logs them by the forger's
// certificate, and the committed results equal an honest run's (on the open
// domain) bit for bit.
TEST(SlowLeastPrivilege,
     ACertifiedWorkerForgingADatasetIsLoggedByItsCertificateAndNothingTrainsOnIt) {
  if (!have_openssl()) GTEST_SKIP() << "openssl not installed";
  const auto start = Clock::now();
  const std::string dir = e2e::fresh_dir("lp_dataset");
  make_pki(dir, "coord:coordinator planner:worker victim:worker forger:worker");
  const std::string campaign = e2e::write_poison_campaign(dir);
  const std::string honest_db = dir + "/honest.sqlite";
  {
    Process coord(e2e::coordinator_args(honest_db, kDomains.arg(1), campaign, "20"),
                  dir + "/honest-coord.log");
    Process worker(worker_args(kDomains.arg(1), dir, "honest", ""), dir + "/honest.log");
    ASSERT_EQ(coord.wait(300), 0) << coord.log() << worker.log();
  }
  const auto honest = e2e::results_of(honest_db);
  ASSERT_EQ(honest.size(), 3u);

  const std::string db = dir + "/ledger.sqlite";
  Process coord(e2e::coordinator_args(db, kDomains.arg(2), campaign, "20",
                                      {"--secure", dir + "/hosts/coord"}),
                dir + "/coord.log");
  Child forger({{"MODE", "forge-datasets"},
                {"DOMAIN", kDomains.arg(2)},
                {"CONFIG", secure_config(dir + "/hosts/forger")},
                {"CAMPAIGN", campaign},
                {"DB", db},
                {"SECONDS", "200"},
                {"LOG", dir + "/forger.log"}});
  std::this_thread::sleep_for(std::chrono::seconds(5));  // the forger publishes first
  auto victim_args = worker_args(kDomains.arg(2), dir, "victim", dir + "/hosts/victim");
  victim_args.insert(victim_args.end(), {"--roles", "train"});
  auto planner_args = worker_args(kDomains.arg(2), dir, "planner", dir + "/hosts/planner");
  planner_args.insert(planner_args.end(), {"--roles", "plan"});
  Process victim(victim_args, dir + "/victim.log");
  Process planner(planner_args, dir + "/planner.log");
  ASSERT_EQ(coord.wait(300), 0) << coord.log() << victim.log();
  ASSERT_EQ(forger.wait(60), 0);
  const std::string out = forger.output();
  char guid[64] = {};
  int before = 0, after = 0;
  ASSERT_EQ(std::sscanf(out.c_str(), "guid %63s before %d after %d", guid, &before, &after), 3)
      << out;
  EXPECT_GE(before, 1) << out;
  EXPECT_GE(after, 1) << out;

  const auto got = e2e::results_of(db);
  ASSERT_EQ(got.size(), honest.size());
  for (const auto& [job, payload] : honest) {
    ASSERT_TRUE(got.count(job)) << "no result of " << job;
    EXPECT_EQ(got.at(job).dump(), payload.dump())
        << "job " << job << " differs: " << nlohmann::json::diff(payload, got.at(job)).dump();
  }
  const std::string who = "(CN=forger,O=tomsweep)";
  EXPECT_GE(count_naming(events(db, coord::EventKind::kRejectedChunk), who), 1) << coord.log();
  EXPECT_NE(coord.log().find(who), std::string::npos) << coord.log();
  const std::string vlog = victim.log();
  EXPECT_NE(vlog.find("rejected chunks of dataset"), std::string::npos) << vlog;
  EXPECT_NE(vlog.find(std::string("sent by participant ") + guid), std::string::npos) << vlog;
  // The victim's cache holds no forged dataset.
  for (const coord::Job& j : coord::expand_jobs(coord::load_campaign(campaign))) {
    if (j.kind != coord::JobKind::kPlan) continue;
    const std::string forged = workers::content_hash(e2e::forged_dataset(j));
    for (const auto& e : fs::recursive_directory_iterator(dir + "/cache-victim"))
      EXPECT_EQ(e.path().filename().string().find(forged), std::string::npos) << e.path();
  }
  std::printf(
      "[ measured ] %d forged datasets before, %d after the planners; %zu results equal "
      "the honest run's; %.0f s\n",
      before, after, got.size(), std::chrono::duration<double>(Clock::now() - start).count());
}

// Issue 28 on the secure domain: while a worker-certified forger writes
// Results (failures and trainers' results), Progress and a Worker
// announcement under worker 'realw's id, `monitor --once --json` run with a
// monitor certificate shows none of them as real and lists each topic as
// unverified; the coordinator commits none and logs the forger by its
// certificate.
TEST(SlowLeastPrivilege, ACertifiedForgersSamplesAreNeverShownAsRealByTheMonitor) {
  if (!have_openssl()) GTEST_SKIP() << "openssl not installed";
  const auto start = Clock::now();
  const std::string dir = e2e::fresh_dir("lp_watched");
  make_pki(dir, "coord:coordinator real:worker forger:worker watcher:monitor");
  const std::string db = dir + "/ledger.sqlite";
  Process coord(e2e::coordinator_args(db, kDomains.arg(8), e2e::kTiny, "60",
                                      {"--secure", dir + "/hosts/coord"}),
                dir + "/coord.log");
  const std::string job_file = dir + "/realw.job";
  Child real({{"MODE", "pose"},
              {"DOMAIN", kDomains.arg(8)},
              {"CONFIG", secure_config(dir + "/hosts/real")},
              {"VICTIM", "realw"},
              {"JOBFILE", job_file},
              {"SECONDS", "120"},
              {"LOG", dir + "/real.log"}});
  std::string mine;
  ASSERT_TRUE(eventually(120, [&] {
    std::ifstream(job_file) >> mine;
    return !mine.empty();
  })) << coord.log();
  Child forger({{"MODE", "forge-watched"},
                {"DOMAIN", kDomains.arg(8)},
                {"CONFIG", secure_config(dir + "/hosts/forger")},
                {"VICTIM", "realw"},
                {"SECONDS", "40"},
                {"LOG", dir + "/forger.log"}});
  std::this_thread::sleep_for(std::chrono::seconds(5));  // forging before the monitor looks
  Process once({"monitor", "--domain", kDomains.arg(8), "--dds-config", "local", "--once", "--json",
                "--seconds", "20", "--secure", dir + "/hosts/watcher"},
               dir + "/once.log");
  ASSERT_EQ(once.wait(90), 0) << once.log();
  e2e::expect_only_what_the_coordinator_trusts(e2e::last_json_line(once.log()), mine,
                                               {"Result", "Progress", "Worker"},
                                               "monitor --once --json");
  ASSERT_EQ(forger.wait(60), 0);
  int rounds = 0;
  const std::string out = forger.output();
  ASSERT_EQ(std::sscanf(out.c_str(), "forged %d", &rounds), 1) << out;
  EXPECT_GE(rounds, 1) << out;
  // The coordinator refused the same samples, naming the certificate.
  EXPECT_TRUE(coord::Ledger::open_existing(db)->results().empty());
  const std::string who = "(CN=forger,O=tomsweep)";
  EXPECT_GE(count_naming(events(db, coord::EventKind::kRejectedResult), who), 1) << coord.log();
  std::printf("[ measured ] %d forged rounds, none shown as real; %.0f s\n", rounds,
              std::chrono::duration<double>(Clock::now() - start).count());
}

}  // namespace
}  // namespace tom
