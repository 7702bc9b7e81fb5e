// DDS Security end to end: a campaign whose coordinator and workers run with
// --secure (certificates and signed documents from deploy/security/make-pki.sh)
// on loopback. Strangers on the same domain, one without DDS Security and one
// with a certificate of another CA, must neither read the campaign's jobs nor
// get a Result into the coordinator; a participant certified by the campaign
// CA must do both. DDS domains kSecurity. Takes 30-60 s (key generation and the
// security handshakes); ctest runs it.
#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <array>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <functional>
#include <map>
#include <sstream>
#include <string>
#include <thread>

#include "coordinator/ledger/ledger.h"
#include "tests/workers/domains.h"
#include "tests/workers/e2e_util.h"
#include "workers/dds/dds.h"
#include "workers/dds/dds_config.h"
#include "workers/protocol/protocol.h"

namespace tom {
namespace {

// This file's DDS domain ids (tests/workers/domains.h).
constexpr tom::test_domains::Range kDomains = tom::test_domains::kSecurity;

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using e2e::eventually;
using e2e::Process;

const std::string kMakePki = std::string(TOM_SOURCE_DIR) + "/deploy/security/make-pki.sh";
constexpr uint32_t kDomain = kDomains[0];  // the campaign's

// A DDS program: this test binary re-executed with TOM_SECURITY_CHILD set
// (e2e::SelfChild), which runs probe_campaign before GoogleTest starts (see
// kChildHook) and exits. Its stdout goes to output(); its stderr (Cyclone's
// own messages, e.g. "handshake failed: ... local issuer") to settings["LOG"].
class Child : public e2e::SelfChild {
 public:
  explicit Child(const std::map<std::string, std::string>& settings)
      : SelfChild(e2e::prefixed_env("TOM_SECURITY_", settings, {"TOM_SECURITY_CHILD=1"}),
                  "TOM_SECURITY_", settings.count("LOG") ? settings.at("LOG") : "/dev/null") {}
};

std::string setting(const char* name) {
  const char* v = std::getenv((std::string("TOM_SECURITY_") + name).c_str());
  return v ? v : "";
}

// For `seconds`: reads tomsweep/Job and, once a second, writes a Result for
// job `probe` of campaign `campaign`. Prints "jobs N matched_result_readers M".
int probe_campaign(const std::string& config, const std::string& probe, const std::string& campaign,
                   double seconds) {
  dds::Participant p(kDomain, config);
  dds::Topic<protocol::Job> tj(p);
  dds::Topic<protocol::Result> tr(p);
  dds::Reader<protocol::Job> jobs(p, tj, protocol::qos::job());
  dds::Writer<protocol::Result> results(p, tr, protocol::qos::result());
  size_t seen = 0;
  uint32_t matched = 0;
  const auto start = Clock::now();
  double first_job_s = -1;
  const auto end = start + std::chrono::duration<double>(seconds);
  auto next_write = Clock::now();
  while (Clock::now() < end) {
    jobs.wait_for_data(std::chrono::milliseconds(200));
    seen += jobs.take_data().size();
    if (seen > 0 && first_job_s < 0)
      first_job_s = std::chrono::duration<double>(Clock::now() - start).count();
    matched = std::max(matched, results.matched_status().current);
    if (Clock::now() >= next_write) {
      protocol::Result r;
      r.job_id = probe;
      r.attempt = 1;
      r.worker_id = probe;
      r.campaign_id = campaign;
      r.ok = true;
      r.payload_json = "{}";
      results.write(r);
      next_write += std::chrono::seconds(1);
    }
  }
  results.wait_for_acks(std::chrono::seconds(1));
  std::printf("jobs %zu matched_result_readers %u first_job_s %f\n", seen, matched, first_job_s);
  return 0;
}

// Before main: a child started by Child probes the campaign and exits.
const int kChildHook = [] {
  if (std::getenv("TOM_SECURITY_CHILD") == nullptr) return 0;
  int code = 100;
  try {
    code = probe_campaign(setting("CONFIG"), setting("PROBE"), setting("CAMPAIGN"),
                          std::stod(setting("SECONDS")));
  } catch (const std::exception& e) {
    std::printf("exception %s\n", e.what());
  }
  std::fflush(stdout);
  std::_Exit(code);
}();

struct Probe {
  size_t jobs = 0;
  uint32_t matched = 0;
  double first_job_s = -1;
};

Probe parse_probe(const std::string& s) {
  Probe p;
  std::istringstream in(s);
  std::string k1, k2, k3;
  in >> k1 >> p.jobs >> k2 >> p.matched >> k3 >> p.first_job_s;
  return p;
}

bool has_rejection(const std::string& db, const std::string& job) {
  try {
    for (const auto& e :
         coord::Ledger::open_existing(db)->events(10000, coord::EventKind::kRejectedResult))
      if (e.job == job) return true;
  } catch (const std::exception&) {
  }
  return false;
}

TEST(SlowSecurity, StrangersCannotReadJobsOrInjectResultsButCertifiedHostsCan) {
  if (std::system("command -v openssl >/dev/null") != 0) GTEST_SKIP() << "openssl not installed";
  const std::string dir = e2e::fresh_dir("security");
  const std::string pki = dir + "/pki", foreign = dir + "/foreign";
  ASSERT_EQ(std::system((kMakePki + " --ca " + dir + "/ca " + pki +
                         " coord:coordinator worker:worker member:worker >/dev/null")
                            .c_str()),
            0);
  ASSERT_EQ(std::system((kMakePki + " --ca " + dir + "/foreign-ca " + foreign +
                         " stranger:worker >/dev/null")
                            .c_str()),
            0);
  const std::string db = dir + "/ledger.sqlite";
  const std::string domain = std::to_string(kDomain);

  // The secure coordinator publishes the campaign's jobs; no worker yet.
  Process coord(e2e::coordinator_args(db, domain, e2e::kTiny, "20", {"--secure", pki + "/coord"}),
                dir + "/coord.log");
  ASSERT_TRUE(eventually(30, [&] { return fs::exists(db); })) << coord.log();
  const std::string campaign = coord::Ledger::open_existing(db)->spec_hash();

  const std::string local = dds::local_config();
  const std::string member_cfg =
      dds::join_configs({local, dds::security_config(dds::security_files(pki + "/member"))});
  const std::string stranger_cfg =
      dds::join_configs({local, dds::security_config(dds::security_files(foreign + "/stranger"))});
  Child plain({{"CONFIG", local},
               {"PROBE", "intruder-plain"},
               {"CAMPAIGN", campaign},
               {"SECONDS", "12"},
               {"LOG", dir + "/plain.log"}});
  Child stranger({{"CONFIG", stranger_cfg},
                  {"PROBE", "intruder-foreign-ca"},
                  {"CAMPAIGN", campaign},
                  {"SECONDS", "12"},
                  {"LOG", dir + "/stranger.log"}});
  Child member({{"CONFIG", member_cfg},
                {"PROBE", "member-probe"},
                {"CAMPAIGN", campaign},
                {"SECONDS", "12"},
                {"LOG", dir + "/member.log"}});
  ASSERT_EQ(member.wait(40), 0);
  ASSERT_EQ(plain.wait(10), 0);
  ASSERT_EQ(stranger.wait(10), 0);
  const Probe pm = parse_probe(member.output()), pp = parse_probe(plain.output()),
              ps = parse_probe(stranger.output());

  // Certified: sees the jobs, and its (bogus) result reaches the coordinator,
  // which rejects it as an unknown job: the channel works.
  EXPECT_GT(pm.jobs, 0u) << coord.log();
  std::printf(
      "[ measured ] certified participant: first Job %.2f s after it started "
      "(discovery + authentication handshake + key exchange)\n",
      pm.first_job_s);
  std::fflush(stdout);  // before the workers below fork
  EXPECT_EQ(pm.matched, 1u);
  EXPECT_TRUE(eventually(10, [&] { return has_rejection(db, "member-probe"); })) << coord.log();
  // Strangers: no job, no matched reader for their results, nothing arrives.
  EXPECT_EQ(pp.jobs, 0u);
  EXPECT_EQ(pp.matched, 0u);
  EXPECT_EQ(ps.jobs, 0u);
  EXPECT_EQ(ps.matched, 0u);
  EXPECT_FALSE(has_rejection(db, "intruder-plain"));
  EXPECT_FALSE(has_rejection(db, "intruder-foreign-ca"));

  // Certified workers run the whole campaign.
  Process w1({"worker", "--domain", domain, "--dds-config", "local", "--secure", pki + "/worker",
              "--slots", "1", "--cache", dir + "/cache1"},
             dir + "/w1.log");
  Process w2({"worker", "--domain", domain, "--dds-config", "local", "--secure", pki + "/worker",
              "--slots", "1", "--cache", dir + "/cache2"},
             dir + "/w2.log");
  ASSERT_EQ(coord.wait(180), 0) << coord.log() << w1.log();
  auto ledger = coord::Ledger::open_existing(db);
  for (const auto& j : ledger->jobs()) EXPECT_EQ(j.state, coord::JobState::kDone) << j.id;
  EXPECT_EQ(ledger->results(coord::JobKind::kTrain).size(), 8u);
  EXPECT_FALSE(has_rejection(db, "intruder-plain"));
  EXPECT_FALSE(has_rejection(db, "intruder-foreign-ca"));
}

TEST(Security, AWorkerWithoutItsCertificateFolderExitsWithCodeTwo) {
  const std::string dir = e2e::fresh_dir("security_bad");
  Process w({"worker", "--domain", kDomains.arg(1), "--dds-config", "local", "--secure",
             dir + "/nothing"},
            dir + "/w.log");
  EXPECT_EQ(w.wait(30), 2) << w.log();
  EXPECT_NE(w.log().find("--secure"), std::string::npos) << w.log();
}

}  // namespace
}  // namespace tom
