// Multi-host configuration (workers/dds/dds_config.h) and the deployment templates
// in deploy/: the unicast XML agrees with its template, the port formula with
// the ports Cyclone really binds, security folders are found and checked, the
// systemd units pass `systemd-analyze verify`, and the Slurm script's worker
// stops on SIGTERM and hands its job back. DDS domains kDdsConfig.
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <array>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>

#include "coordinator/ledger/ledger.h"
#include "sim/base/error.h"
#include "tests/workers/domains.h"
#include "tests/workers/e2e_util.h"
#include "workers/dds/dds.h"
#include "workers/dds/dds_config.h"

namespace tom {
namespace {

// This file's DDS domain ids (tests/workers/domains.h).
constexpr tom::test_domains::Range kDomains = tom::test_domains::kDdsConfig;

namespace fs = std::filesystem;
using e2e::eventually;

const std::string kSrc = TOM_SOURCE_DIR;

// XML without declaration, comments and whitespace between tags.
std::string normalise(std::string x) {
  x = std::regex_replace(x, std::regex("<\\?xml[^>]*\\?>"), "");
  x = std::regex_replace(x, std::regex("<!--[\\s\\S]*?-->"), "");
  x = std::regex_replace(x, std::regex(">\\s+<"), "><");
  x = std::regex_replace(x, std::regex("^\\s+|\\s+$"), "");
  return x;
}

TEST(HostConfig, UnicastConfigIsTheTemplateFileWithPeersAndInterfaceFilledIn) {
  std::string t = e2e::slurp(kSrc + "/deploy/cyclonedds-unicast.xml.in");
  ASSERT_FALSE(t.empty());
  t = std::regex_replace(t, std::regex("@INTERFACE@"), "eth0");
  t = std::regex_replace(t, std::regex("@PEERS@"),
                         "<Peer Address=\"10.1.0.1\"/><Peer Address=\"node2\"/>");
  dds::UnicastConfig c;
  c.peers = {"10.1.0.1", "node2"};
  c.interface = "eth0";
  EXPECT_EQ(normalise(t), normalise(dds::unicast_config(c)));
}

TEST(HostConfig, InterfaceIsNamedByAddressOrByName) {
  dds::UnicastConfig c;
  c.peers = {"a"};
  c.interface = "192.168.1.7";
  EXPECT_NE(dds::unicast_config(c).find("<NetworkInterface address=\"192.168.1.7\"/>"),
            std::string::npos);
  c.interface = "enp3s0";
  EXPECT_NE(dds::unicast_config(c).find("<NetworkInterface name=\"enp3s0\"/>"), std::string::npos);
  c.interface.clear();
  EXPECT_EQ(dds::unicast_config(c).find("NetworkInterface"), std::string::npos);
}

TEST(HostConfig, BadPeersAndSettingsAreRefusedWithTheReason) {
  EXPECT_EQ(dds::parse_peers(" a, b ,10.0.0.3"), (std::vector<std::string>{"a", "b", "10.0.0.3"}));
  EXPECT_THROW(dds::parse_peers(""), InputError);
  EXPECT_THROW(dds::parse_peers("a,,b"), InputError);
  EXPECT_THROW(dds::parse_peers("a,"), InputError);
  dds::UnicastConfig c;
  EXPECT_THROW(dds::unicast_config(c), InputError);  // no peers
  c.peers = {"a\"/><Evil"};
  try {
    dds::unicast_config(c);
    FAIL() << "accepted a peer that breaks the XML";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--peers"), std::string::npos) << e.what();
  }
  c.peers = {"a"};
  c.max_participant_index = 120;
  EXPECT_THROW(dds::unicast_config(c), InputError);
  c.max_participant_index = 20;
  c.fragment_size = 14700;
  EXPECT_THROW(dds::unicast_config(c), InputError);
}

TEST(HostConfig, PortFormulaMatchesTheFirewallTable) {
  const dds::PortRange p0 = dds::ports(0, 20);
  EXPECT_EQ(p0.multicast_discovery, 7400u);
  EXPECT_EQ(p0.multicast_data, 7401u);
  EXPECT_EQ(p0.unicast_first, 7410u);
  EXPECT_EQ(p0.unicast_last, 7449u);
  const dds::PortRange p7 = dds::ports(7, 20);
  EXPECT_EQ(p7.multicast_discovery, 9150u);
  EXPECT_EQ(p7.unicast_last, 9199u);
  EXPECT_EQ(dds::ports(232, 1).unicast_last, 65411u);
  EXPECT_THROW(dds::ports(232, 120), InputError);
}

// UDP ports bound by this process (from /proc/net/udp, all of this netns).
std::set<uint32_t> bound_udp_ports() {
  std::set<uint32_t> out;
  std::ifstream in("/proc/net/udp");
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    std::istringstream l(line);
    std::string sl, local;
    l >> sl >> local;
    const auto colon = local.find(':');
    if (colon != std::string::npos) out.insert(std::stoul(local.substr(colon + 1), nullptr, 16));
  }
  return out;
}

TEST(HostConfig, CycloneBindsTheUnicastPortsOfTheFormula) {
  const uint32_t domain = kDomains[0];
  dds::UnicastConfig c;
  c.peers = {"127.0.0.1"};
  c.interface = "127.0.0.1";
  const dds::PortRange r = dds::ports(domain, c.max_participant_index);
  std::set<uint32_t> mine;
  {
    dds::Participant p(domain, dds::unicast_config(c));
    const auto ports = bound_udp_ports();
    for (uint32_t port = r.unicast_first; port <= r.unicast_last; ++port)
      if (ports.count(port)) mine.insert(port);
    EXPECT_EQ(ports.count(r.multicast_discovery), 0u) << "multicast is off";
  }
  // Index i: discovery on 7410 + 250 d + 2 i, data on the next port.
  ASSERT_EQ(mine.size(), 2u);
  const uint32_t first = *mine.begin();
  EXPECT_EQ((first - r.unicast_first) % 2, 0u);
  EXPECT_EQ(*mine.rbegin(), first + 1);
}

TEST(HostConfig, SecurityFilesAreFoundInAHostFolderOrByHostNameAndMissingOnesNamed) {
  const std::string dir = e2e::fresh_dir("secfiles");
  const std::string host = dir + "/node7";
  fs::create_directories(host);
  for (const char* f : {"ca.pem", "cert.pem", "key.pem", "governance.p7s", "permissions.p7s"})
    std::ofstream(host + "/" + f) << "x";
  EXPECT_EQ(dds::security_files(host).certificate, host + "/cert.pem");
  EXPECT_EQ(dds::security_files(dir, "node7").governance, host + "/governance.p7s");
  fs::remove(host + "/permissions.p7s");
  try {
    dds::security_files(host);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("permissions.p7s"), std::string::npos) << e.what();
  }
  EXPECT_THROW(dds::security_files(dir, "other"), InputError);
  EXPECT_THROW(dds::security_files(dir + "/none"), InputError);
}

TEST(HostConfig, SecurityConfigNamesThePluginLibrariesByFullPath) {
  const std::string plugins = dds::security_plugin_dir();
  for (const char* lib : {"auth", "ac", "crypto"})
    EXPECT_TRUE(fs::exists(plugins + "/libdds_security_" + std::string(lib) + ".so")) << plugins;
  dds::SecurityFiles f{"/p/ca.pem", "/p/cert.pem", "/p/key.pem", "/p/g.p7s", "/p/perm.p7s",
                       "",          "/p"};
  EXPECT_EQ(dds::security_config(f).find("<CRL>"), std::string::npos);
  f.crl = "/p/crl.pem";
  const std::string x = dds::security_config(f);
  EXPECT_NE(x.find("<CRL>file:/p/crl.pem</CRL>"), std::string::npos) << x;
  EXPECT_NE(x.find("path=\"" + plugins + "/libdds_security_auth.so\""), std::string::npos) << x;
  EXPECT_NE(x.find("<IdentityCertificate>file:/p/cert.pem</IdentityCertificate>"),
            std::string::npos);
  EXPECT_NE(x.find("<PermissionsCA>file:/p/ca.pem</PermissionsCA>"), std::string::npos);
  f.ca = "/a,b/ca.pem";
  EXPECT_THROW(dds::security_config(f), InputError);
}

TEST(HostConfig, HostConfigCombinesPeersAndSecurityAndRefusesContradictions) {
  dds::HostOptions o;
  EXPECT_EQ(dds::host_config("BASE", true, o), "BASE");
  o.peers = "h1,h2";
  EXPECT_THROW(dds::host_config("BASE", true, o), InputError);
  EXPECT_NE(dds::host_config("", false, o).find("<Peer Address=\"h2\"/>"), std::string::npos);
  o.peers.clear();
  o.interface = "eth0";
  EXPECT_THROW(dds::host_config("", false, o), InputError);
}

TEST(HostConfig, MakePkiSignsDocumentsAndCertificatesThatOpensslVerifies) {
  const std::string dir = e2e::fresh_dir("pki"), ca = dir + "/ca", out = dir + "/hosts";
  const std::string pki = kSrc + "/deploy/security/make-pki.sh --ca " + ca + " ";
  std::string text;
  ASSERT_EQ(e2e::sh(pki + out + " alpha:coordinator beta:worker", &text), 0) << text;
  for (const char* h : {"alpha", "beta"}) {
    const std::string d = out + "/" + h;
    EXPECT_EQ(e2e::sh("openssl verify -crl_check -CAfile " + d + "/ca.pem -CRLfile " + d +
                          "/crl.pem " + d + "/cert.pem",
                      &text),
              0)
        << text;
    for (const char* doc : {"governance", "permissions"})
      EXPECT_EQ(e2e::sh("openssl smime -verify -in " + d + "/" + doc + ".p7s -CAfile " + d +
                            "/ca.pem -out /dev/null",
                        &text),
                0)
          << text;
    EXPECT_EQ(fs::status(d + "/key.pem").permissions() & fs::perms::others_read, fs::perms::none);
    EXPECT_NO_THROW(dds::security_files(d));
    EXPECT_FALSE(dds::security_files(d).crl.empty());
    // A host certificate is no CA and says what its key is for.
    ASSERT_EQ(e2e::sh("openssl x509 -noout -text -in " + d + "/cert.pem", &text), 0);
    EXPECT_NE(text.find("CA:FALSE"), std::string::npos) << text;
    EXPECT_NE(text.find("Digital Signature"), std::string::npos) << text;
    EXPECT_NE(text.find("TLS Web Client Authentication"), std::string::npos) << text;
    // Only that host's grant, and no key of the CA, travels with its folder.
    ASSERT_EQ(e2e::sh("openssl smime -verify -in " + d + "/permissions.p7s -CAfile " + d +
                          "/ca.pem 2>/dev/null",
                      &text),
              0);
    EXPECT_NE(text.find(std::string("<subject_name>CN=") + h + ",O=tomsweep"), std::string::npos);
    EXPECT_EQ(text.find(std::string("CN=") + (h[0] == 'a' ? "beta" : "alpha")), std::string::npos)
        << text;
    for (const auto& e : fs::recursive_directory_iterator(d))
      EXPECT_EQ(e.path().filename().string().find("ca.key"), std::string::npos) << e.path();
  }
  // Grants follow the roles: only coordinators publish Job; the 30-day default.
  const std::string alpha = e2e::slurp(ca + "/grants/alpha.xml"),
                    beta = e2e::slurp(ca + "/grants/beta.xml");
  const auto published = [](const std::string& g) {
    return g.substr(g.find("<publish>"), g.find("</publish>") - g.find("<publish>"));
  };
  EXPECT_NE(published(alpha).find("tomsweep/Job"), std::string::npos) << alpha;
  EXPECT_EQ(published(beta).find("tomsweep/Job"), std::string::npos) << beta;
  EXPECT_NE(published(beta).find("tomsweep/Result"), std::string::npos) << beta;
  EXPECT_TRUE(fs::exists(out + "/alpha/peers/beta.pem"));  // coordinators name senders
  EXPECT_FALSE(fs::exists(out + "/beta/peers"));
  EXPECT_NE(e2e::slurp(ca + "/governance.xml").find("<rtps_protection_kind>ENCRYPT"),
            std::string::npos);
  // A later run adds a host and keeps the CA and the existing identities.
  const std::string ca_pem = e2e::slurp(ca + "/ca.pem"),
                    alpha_cert = e2e::slurp(out + "/alpha/cert.pem");
  ASSERT_EQ(e2e::sh(pki + out + " gamma:monitor", &text), 0) << text;
  EXPECT_EQ(e2e::slurp(ca + "/ca.pem"), ca_pem);
  EXPECT_EQ(e2e::slurp(out + "/alpha/cert.pem"), alpha_cert);
  EXPECT_TRUE(fs::exists(out + "/alpha/peers/gamma.pem"));
  EXPECT_EQ(e2e::slurp(ca + "/grants/gamma.xml").find("<publish>"), std::string::npos);
  // Revoking a host: its folder goes, the CRL lists its certificate.
  const std::string beta_cert = out + "/beta-old.pem";
  fs::copy_file(out + "/beta/cert.pem", beta_cert);
  ASSERT_EQ(e2e::sh(pki + "--revoke beta " + out, &text), 0) << text;
  EXPECT_FALSE(fs::exists(out + "/beta"));
  EXPECT_NE(e2e::sh("openssl verify -crl_check -CAfile " + out + "/alpha/ca.pem -CRLfile " + out +
                        "/alpha/crl.pem " + beta_cert,
                    &text),
            0)
      << text;
  // Refused: a bad name, a host without role, an unknown role, no --ca, the
  // CA inside the host output.
  EXPECT_EQ(e2e::sh(pki + out + " 'bad name:worker'", &text), 2) << text;
  EXPECT_EQ(e2e::sh(pki + out + " delta", &text), 2) << text;
  EXPECT_EQ(e2e::sh(pki + out + " delta:boss", &text), 2) << text;
  EXPECT_EQ(e2e::sh(kSrc + "/deploy/security/make-pki.sh " + out + " delta:worker", &text), 2)
      << text;
  EXPECT_EQ(
      e2e::sh(kSrc + "/deploy/security/make-pki.sh --ca " + out + "/ca " + out + " delta:worker",
              &text),
      2)
      << text;
  EXPECT_FALSE(fs::exists(out + "/delta"));
}

TEST(HostConfig, MakePkiEncryptsTheCaKeyWithAPassphraseAndNeedsItAfterwards) {
  const std::string dir = e2e::fresh_dir("pki_pass"), ca = dir + "/ca", out = dir + "/hosts";
  const std::string pki = kSrc + "/deploy/security/make-pki.sh --ca " + ca + " " + out;
  std::string text;
  ASSERT_EQ(e2e::sh("TOMSWEEP_CA_PASSPHRASE=s3cret " + pki + " a:worker", &text), 0) << text;
  EXPECT_NE(e2e::slurp(ca + "/ca.key").find("ENCRYPTED"), std::string::npos);
  EXPECT_EQ(e2e::sh("env -u TOMSWEEP_CA_PASSPHRASE " + pki + " b:worker", &text), 2) << text;
  EXPECT_NE(text.find("TOMSWEEP_CA_PASSPHRASE"), std::string::npos) << text;
  EXPECT_EQ(e2e::sh("TOMSWEEP_CA_PASSPHRASE=wrong " + pki + " b:worker", &text), 2) << text;
  EXPECT_FALSE(fs::exists(out + "/b"));
  ASSERT_EQ(e2e::sh("TOMSWEEP_CA_PASSPHRASE=s3cret " + pki + " b:worker", &text), 0) << text;
  EXPECT_EQ(e2e::sh("openssl smime -verify -in " + out + "/b/permissions.p7s -CAfile " + out +
                        "/b/ca.pem -out /dev/null",
                    &text),
            0)
      << text;
}

TEST(Deploy, SystemdUnitsPassSystemdAnalyzeVerify) {
  if (e2e::sh("command -v systemd-analyze") != 0) GTEST_SKIP() << "systemd-analyze not installed";
  const std::string dir = e2e::fresh_dir("systemd");
  // The units name /usr/local/bin/tomsweep; verify against the built binary.
  for (const char* unit : {"tomsweep-worker@.service", "tomsweep-coordinator.service"}) {
    std::string text = e2e::slurp(kSrc + "/deploy/systemd/" + unit);
    ASSERT_NE(text.find("/usr/local/bin/tomsweep "), std::string::npos) << unit;
    text = std::regex_replace(text, std::regex("/usr/local/bin/tomsweep"), e2e::kTomsweep);
    std::ofstream(dir + "/" + unit) << text;
  }
  std::string out;
  const int rc = e2e::sh("cd " + dir +
                             " && systemd-analyze verify --man=no ./tomsweep-worker@7.service "
                             "./tomsweep-coordinator.service",
                         &out);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_EQ(out, "") << "systemd-analyze has remarks:\n" << out;
}

// A process running `argv` with `env` added, output to `log`; SIGKILLed on
// destruction.
class Script {
 public:
  Script(const std::vector<std::string>& argv, const std::vector<std::string>& env,
         const std::string& log) {
    pid_ = fork();
    if (pid_ == 0) {
      prctl(PR_SET_PDEATHSIG, SIGKILL);
      setpgid(0, 0);
      std::FILE* f = std::freopen(log.c_str(), "a", stdout);
      if (f) dup2(fileno(stdout), STDERR_FILENO);
      for (const auto& e : env) putenv(const_cast<char*>(e.c_str()));
      std::vector<char*> a;
      for (const auto& s : argv) a.push_back(const_cast<char*>(s.c_str()));
      a.push_back(nullptr);
      execvp(a[0], a.data());
      _exit(127);
    }
  }
  ~Script() {
    if (!exited_) {
      ::kill(-pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
  }
  void signal(int sig) { ::kill(pid_, sig); }
  int wait(double seconds) {
    int st = 0;
    if (!eventually(seconds, [&] { return waitpid(pid_, &st, WNOHANG) == pid_; })) return -1;
    exited_ = true;
    return WIFEXITED(st) ? WEXITSTATUS(st) : -2;
  }

 private:
  pid_t pid_ = -1;
  bool exited_ = false;
};

TEST(SlowDeploy, SlurmWorkerStopsCleanlyOnSigtermAndItsJobIsHandedBack) {
  const std::string dir = e2e::fresh_dir("slurm");
  const std::string db = dir + "/ledger.sqlite";
  // Two trainer jobs of 15 epochs each: long enough that the signal lands
  // in the middle of one.
  const std::string campaign = dir + "/slurm.toml";
  std::ofstream(campaign) << "name = \"slurm\"\nroot_seed = 5\n\n[grid]\nmaps = [2]\n"
                             "lr = [0.001]\nseed = [1, 2]\narch = [\"bel\"]\n"
                             "test_agents = [250]\n\n[planner]\ntrajectories = 4\ntest_maps = 2\n\n"
                             "[training]\nmax_epochs = 15\nmin_epochs = 15\npatience = 15\n"
                             "milestones = [10]\nvalidation_maps = 1\n";
  // srun stand-in: drops its options and runs the task (one node).
  std::ofstream(dir + "/srun") << "#!/bin/sh\nwhile [ \"${1#-}\" != \"$1\" ]; do shift; done\n"
                                  "exec \"$@\"\n";
  fs::permissions(dir + "/srun", fs::perms::owner_all);
  const std::string domain = kDomains.arg(1);
  // A long lease: the job can only move this fast because the worker left.
  e2e::Process coord({"coordinator", campaign, "--db", db, "--domain", domain, "--peers",
                      "127.0.0.1", "--interface", "127.0.0.1", "--lease", "120"},
                     dir + "/coord.log");
  e2e::Process other({"worker", "--domain", domain, "--peers", "127.0.0.1", "--interface",
                      "127.0.0.1", "--slots", "1", "--id", "other", "--cache", dir + "/cache-o"},
                     dir + "/other.log");
  const char* path = std::getenv("PATH");
  Script batch(
      {"bash", kSrc + "/deploy/slurm/workers.sbatch"},
      {"PATH=" + dir + ":" + (path ? path : "/usr/bin:/bin"), "TOMSWEEP_DOMAIN=" + domain,
       "TOMSWEEP_PEERS=127.0.0.1", "TOMSWEEP_INTERFACE=127.0.0.1", "TOMSWEEP_BIN=" + e2e::kTomsweep,
       "TOMSWEEP_CACHE=" + dir + "/cache-s", "SLURM_CPUS_ON_NODE=1", "SLURM_JOB_ID=4242"},
      dir + "/slurm.log");
  std::string job;
  int attempt = 0;
  ASSERT_TRUE(eventually(120, [&] {
    if (!fs::exists(db)) return false;
    try {
      for (const auto& j :
           coord::Ledger::open_existing(db)->jobs_in_state(coord::JobState::kRunning))
        if (j.kind == coord::JobKind::kTrain && j.worker != "other") {
          job = j.id;
          attempt = j.attempt;
          return true;
        }
    } catch (const std::exception&) {
    }
    return false;
  })) << coord.log();
  batch.signal(SIGTERM);  // what scancel / the time limit does to the batch shell
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(batch.wait(30), 0) << e2e::slurp(dir + "/slurm.log");
  EXPECT_NE(e2e::slurp(dir + "/slurm.log").find("stopped"), std::string::npos)
      << e2e::slurp(dir + "/slurm.log");
  // Handed back at once (not after the 120 s lease) and finished elsewhere.
  EXPECT_TRUE(eventually(20, [&] {
    try {
      const auto j = coord::Ledger::open_existing(db)->job(job);
      return j && j->attempt > attempt;
    } catch (const std::exception&) {
      return false;
    }
  })) << coord.log();
  const double handed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_LT(handed, 30.0);
  ASSERT_EQ(coord.wait(180), 0) << coord.log();
  auto ledger = coord::Ledger::open_existing(db);
  std::map<std::string, int> results;
  for (const auto& r : ledger->results()) ++results[r.job];
  for (const auto& j : ledger->jobs()) {
    EXPECT_EQ(j.state, coord::JobState::kDone) << j.id;
    EXPECT_EQ(results[j.id], 1) << j.id;
  }
  EXPECT_EQ(ledger->job(job)->worker, "other");
}

// Issue 28: the socket receive buffer of each generated configuration is the
// one its file and its documentation state: loopback (local_config,
// deploy/cyclonedds-local.xml, docs/dds.md) 4 MiB; --peers (unicast_config,
// deploy/cyclonedds-unicast.xml.in, docs/deploy.md) 8 MiB, and docs/dds.md
// says that --peers differs.
TEST(HostConfig, EachConfigurationsSocketBufferIsTheOneItsFileAndDocsState) {
  auto receive_max = [](const std::string& xml) {
    std::smatch m;
    return std::regex_search(xml, m,
                             std::regex("<SocketReceiveBufferSize min=\"default\" "
                                        "max=\"([0-9]+)MiB\"/>"))
               ? m[1].str()
               : std::string("none");
  };
  auto doc_max = [](const std::string& md) {
    std::smatch m;
    return std::regex_search(md, m,
                             std::regex("`(?:Internal/)?SocketReceiveBufferSize` \\| min "
                                        "default, max ([0-9]+) MiB"))
               ? m[1].str()
               : std::string("none");
  };
  const std::string src = std::string(TOM_SOURCE_DIR) + "/";
  dds::UnicastConfig u;
  u.peers = {"127.0.0.1"};
  const std::string local = receive_max(dds::local_config());
  EXPECT_EQ(local, "4");
  EXPECT_EQ(receive_max(e2e::slurp(src + "deploy/cyclonedds-local.xml")), local);
  EXPECT_EQ(doc_max(e2e::slurp(src + "docs/dds.md")), local);
  const std::string unicast = receive_max(dds::unicast_config(u));
  EXPECT_EQ(unicast, "8");
  EXPECT_EQ(receive_max(e2e::slurp(src + "deploy/cyclonedds-unicast.xml.in")), unicast);
  EXPECT_EQ(doc_max(e2e::slurp(src + "docs/deploy.md")), unicast);
  EXPECT_NE(e2e::slurp(src + "docs/dds.md")
                .find("`--peers` (even `--peers 127.0.0.1`) uses the "
                      "network configuration instead, max " +
                      unicast + " MiB"),
            std::string::npos);
}

}  // namespace
}  // namespace tom
