// Multi-host tests without a real network: each test builds its own hosts as
// Linux network namespaces (`ip netns`) joined by veth pairs to a bridge in a
// "switch" namespace, on private addresses 10.231.0.0/24 that exist only
// inside them. Real tomsweep processes (or forked DDS programs) run inside the
// namespaces over unicast discovery (--peers). Needs root and iproute2's
// `ip`; skips with the reason otherwise. Namespaces are deleted by the
// fixture's destructor whatever happens, and stale ones of killed earlier
// runs (prefix "tsw", dead pid) at the next start. DDS domains kNetns.
//
// The Slow* tests take 20-60 s each; ctest runs them (they must pass in CI).
#include <fcntl.h>
#include <sched.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "coordinator/ledger/ledger.h"
#include "tests/workers/domains.h"
#include "tests/workers/e2e_util.h"
#include "workers/dds/dds.h"
#include "workers/dds/dds_config.h"
#include "workers/nodes/dataset_cache.h"
#include "workers/protocol/protocol.h"

namespace tom {
namespace {

// This file's DDS domain ids (tests/workers/domains.h).
constexpr tom::test_domains::Range kDomains = tom::test_domains::kNetns;

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using e2e::eventually;

// Deletes namespaces "tsw<pid>..." left by test processes that no longer exist.
void delete_stale_namespaces() {
  std::string list;
  if (e2e::sh("ip netns list", &list) != 0) return;
  std::istringstream in(list);
  std::string line;
  while (std::getline(in, line)) {
    const std::string name = line.substr(0, line.find(' '));
    if (name.rfind("tsw", 0) != 0) continue;
    const std::string digits = name.substr(3, name.find('_') - 3);
    if (digits.empty() || digits.find_first_not_of("0123456789") != std::string::npos) continue;
    if (fs::exists("/proc/" + digits)) continue;
    e2e::sh("ip netns del " + name);
  }
}

// N hosts 10.231.0.1..N (interface eth0 in namespace host(i)) on one bridge in
// namespace sw(); link(i, false) pulls host i's cable out of the switch.
class Hosts {
 public:
  // Empty if namespaces can be made here, else why not.
  static std::string unavailable() {
    if (geteuid() != 0) return "creating network namespaces needs root (CI runs as root)";
    if (e2e::sh("command -v ip") != 0) return "iproute2's `ip` is not installed";
    std::string out;
    const std::string probe = "tsw" + std::to_string(getpid()) + "_probe";
    if (e2e::sh("ip netns add " + probe, &out) != 0)
      return "`ip netns add` failed (no CAP_SYS_ADMIN or no netns support): " + out;
    e2e::sh("ip netns del " + probe);
    return {};
  }

  Hosts(const std::string& tag, int n) : prefix_("tsw" + std::to_string(getpid()) + "_" + tag) {
    delete_stale_namespaces();
    try {
      add_ns(sw());
      run("ip -n " + sw() + " link add br0 type bridge");
      run("ip -n " + sw() + " link set br0 up");
      for (int i = 0; i < n; ++i) {
        add_ns(host(i));
        const std::string port = "p" + std::to_string(i);
        run("ip -n " + sw() + " link add " + port + " type veth peer name eth0 netns " + host(i));
        run("ip -n " + sw() + " link set " + port + " master br0 up");
        run("ip -n " + host(i) + " addr add " + ip(i) + "/24 dev eth0");
        run("ip -n " + host(i) + " link set eth0 up");
        run("ip -n " + host(i) + " link set lo up");
      }
      // Wait until every switch port forwards (no STP: at once, normally).
      std::string state;
      if (!eventually(10, [&] {
            e2e::sh("bridge -n " + sw() + " link show", &state);
            size_t k = 0, pos = 0;
            while ((pos = state.find("state forwarding", pos)) != std::string::npos) ++k, ++pos;
            return k == static_cast<size_t>(n);
          }))
        throw std::runtime_error("switch ports not forwarding: " + state);
    } catch (...) {
      cleanup();
      throw;
    }
  }
  ~Hosts() { cleanup(); }
  Hosts(const Hosts&) = delete;
  Hosts& operator=(const Hosts&) = delete;

  std::string sw() const { return prefix_ + "_sw"; }
  std::string host(int i) const { return prefix_ + "_h" + std::to_string(i); }
  static std::string ip(int i) { return "10.231.0." + std::to_string(i + 1); }
  std::string peers(int n) const {
    std::string s;
    for (int i = 0; i < n; ++i) s += (i ? "," : "") + ip(i);
    return s;
  }
  // Host i's cable: down cuts it off from every other host, up restores it.
  void link(int i, bool up) {
    run("ip -n " + sw() + " link set p" + std::to_string(i) + (up ? " up" : " down"));
  }

 private:
  void add_ns(const std::string& name) {
    run("ip netns add " + name);
    made_.push_back(name);
  }
  static void run(const std::string& cmd) {
    std::string out;
    if (e2e::sh(cmd, &out) != 0) throw std::runtime_error("`" + cmd + "` failed: " + out);
  }
  void cleanup() {
    for (auto it = made_.rbegin(); it != made_.rend(); ++it) e2e::sh("ip netns del " + *it);
    made_.clear();
  }
  std::string prefix_;
  std::vector<std::string> made_;
};

// Enters namespace `ns` (in a child process, before exec or DDS use).
void enter(const std::string& ns) {
  const int fd = open(("/run/netns/" + ns).c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0 || setns(fd, CLONE_NEWNET) != 0) _exit(126);
  close(fd);
}

// A tomsweep process inside a namespace; SIGKILLed on destruction.
class NsProcess {
 public:
  NsProcess(const std::string& ns, const std::vector<std::string>& args, const std::string& log,
            const std::vector<std::string>& env = {})
      : log_(log) {
    pid_ = fork();
    if (pid_ == 0) {
      prctl(PR_SET_PDEATHSIG, SIGKILL);
      enter(ns);
      for (const auto& e : env) putenv(const_cast<char*>(e.c_str()));
      std::FILE* f = std::freopen(log.c_str(), "a", stdout);
      if (f) dup2(fileno(stdout), STDERR_FILENO);
      std::vector<char*> argv{const_cast<char*>(e2e::kTomsweep.c_str())};
      for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
      argv.push_back(nullptr);
      execv(e2e::kTomsweep.c_str(), argv.data());
      _exit(127);
    }
  }
  ~NsProcess() { kill9(); }
  NsProcess(const NsProcess&) = delete;
  NsProcess& operator=(const NsProcess&) = delete;
  pid_t pid() const { return pid_; }
  void kill9() {
    if (pid_ > 0 && !exited_) {
      ::kill(pid_, SIGKILL);
      waitpid(pid_, &status_, 0);
      exited_ = true;
    }
  }
  int wait(double seconds) {
    const bool ok = eventually(seconds, [&] {
      if (!exited_ && waitpid(pid_, &status_, WNOHANG) == pid_) exited_ = true;
      return exited_;
    });
    if (!ok) return -1;
    return WIFEXITED(status_) ? WEXITSTATUS(status_) : -2;
  }
  std::string log() const { return e2e::slurp(log_); }

 private:
  std::string log_;
  pid_t pid_ = -1;
  int status_ = 0;
  bool exited_ = false;
};

// A DDS program inside namespace `ns`: this test binary re-executed with
// TOM_NETNS_CHILD=role (and the role's TOM_NETNS_* settings, e2e::SelfChild),
// which runs the role before GoogleTest starts (see kChildHook) and exits
// with its code. Its stdout goes to output().
class NsChild : public e2e::SelfChild {
 public:
  NsChild(const std::string& ns, const std::string& role,
          const std::map<std::string, std::string>& settings)
      : SelfChild(e2e::prefixed_env("TOM_NETNS_", settings,
                                    {"TOM_NETNS_CHILD=" + role, "TOM_NETNS_NS=" + ns}),
                  "TOM_NETNS_") {}
};

std::vector<uint8_t> synthetic_dataset(size_t bytes, uint64_t seed) {
  std::vector<uint8_t> v(bytes);
  uint64_t x = seed * 0x9E3779B97F4A7C15ull + 1;
  for (size_t i = 0; i < bytes; ++i) {
    x ^= x << 13;
    x ^= x >> 7;
    x ^= x << 17;
    v[i] = static_cast<uint8_t>(x >> 24);
  }
  return v;
}

#define SKIP_WITHOUT_NETNS()                                            \
  do {                                                                  \
    const std::string why = Hosts::unavailable();                       \
    if (!why.empty()) GTEST_SKIP() << "no network namespaces: " << why; \
  } while (0)

// ---------------------------------------------------------------------------
// A dataset the size of the 300-map training set crosses two hosts intact.

// Roles of the DDS programs run by NsChild. Settings come from TOM_NETNS_*:
// DOMAIN, CONFIG (Cyclone XML), BYTES. Each prints one line of results.
std::string setting(const char* name) {
  const char* v = std::getenv((std::string("TOM_NETNS_") + name).c_str());
  return v ? v : "";
}

constexpr int kRounds = 200;  // latency round trips

int dataset_writer(const dds::Participant& p, size_t size) {
  const std::vector<uint8_t> bytes = synthetic_dataset(size, 1);
  const uint32_t n =
      static_cast<uint32_t>((size + workers::kDatasetChunkBytes - 1) / workers::kDatasetChunkBytes);
  dds::Topic<protocol::Dataset> topic(p);
  dds::Writer<protocol::Dataset> w(p, topic, protocol::qos::dataset());
  if (!w.wait_for_matched(1, std::chrono::seconds(20))) {
    std::printf("no reader matched within 20 s\n");
    return 4;
  }
  const auto t0 = Clock::now();
  for (uint32_t i = 0; i < n; ++i) {
    protocol::Dataset c;
    c.dataset_id = "netns-transfer";
    c.chunk_index = i;
    c.campaign_id = "test";
    c.total_chunks = n;
    c.total_bytes = size;
    const size_t b = i * workers::kDatasetChunkBytes;
    const size_t e = std::min(size, b + workers::kDatasetChunkBytes);
    c.chunk.assign(bytes.begin() + static_cast<long>(b), bytes.begin() + static_cast<long>(e));
    w.write(c);
  }
  const bool acked = w.wait_for_acks(std::chrono::seconds(60));
  const double secs = std::chrono::duration<double>(Clock::now() - t0).count();
  std::printf("write_s %f %s\n", secs, acked ? "acked" : "NOT-acked");
  std::fflush(stdout);
  // Stay until the reader is gone, so it can fetch retransmits to the end.
  for (int i = 0; i < 300 && w.matched_status().current > 0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  return acked ? 0 : 5;
}

int dataset_reader(const dds::Participant& p, size_t size) {
  const uint32_t n =
      static_cast<uint32_t>((size + workers::kDatasetChunkBytes - 1) / workers::kDatasetChunkBytes);
  dds::Topic<protocol::Dataset> topic(p);
  dds::Reader<protocol::Dataset> r(p, topic, protocol::qos::dataset());
  std::vector<uint8_t> got(size);
  std::vector<bool> have(n, false);
  uint32_t count = 0;
  Clock::time_point first{};
  const auto end = Clock::now() + std::chrono::seconds(60);
  while (count < n && Clock::now() < end) {
    r.wait_for_data(std::chrono::seconds(1));
    for (auto& s : r.take(64)) {
      const uint32_t i = s.data.chunk_index;
      if (!s.info.valid || i >= n || have[i]) continue;
      if (count == 0) first = Clock::now();
      have[i] = true;
      ++count;
      const size_t off = i * workers::kDatasetChunkBytes;
      if (off + s.data.chunk.size() > size) return 6;
      std::copy(s.data.chunk.begin(), s.data.chunk.end(), got.begin() + static_cast<long>(off));
    }
  }
  const double secs = std::chrono::duration<double>(Clock::now() - first).count();
  std::printf("chunks %u hash %s read_s %f\n", count, workers::content_hash(got).c_str(), secs);
  return count == n ? 0 : 3;
}

// The "worker" of the latency test: answers every Job with a Progress.
int latency_worker(const dds::Participant& p) {
  dds::Topic<protocol::Job> tj(p);
  dds::Topic<protocol::Progress> tp(p);
  dds::Reader<protocol::Job> r(p, tj, protocol::qos::job());
  dds::Writer<protocol::Progress> w(p, tp, protocol::qos::progress());
  int seen = 0;
  const auto end = Clock::now() + std::chrono::seconds(60);
  while (seen < kRounds && Clock::now() < end) {
    r.wait_for_data(std::chrono::milliseconds(500));
    for (const auto& j : r.take_data()) {
      protocol::Progress pr;
      pr.job_id = j.job_id;
      pr.attempt = j.attempt;
      pr.worker_id = j.worker_id;
      w.write(pr);
      ++seen;
    }
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  std::printf("answered %d\n", seen);
  return seen == kRounds ? 0 : 3;
}

// The "coordinator": writes an assigned Job, waits for the worker's Progress.
int latency_coordinator(const dds::Participant& p) {
  dds::Topic<protocol::Job> tj(p);
  dds::Topic<protocol::Progress> tp(p);
  dds::Writer<protocol::Job> w(p, tj, protocol::qos::job());
  dds::Reader<protocol::Progress> r(p, tp, protocol::qos::progress());
  if (!w.wait_for_matched(1, std::chrono::seconds(20)) ||
      !r.wait_for_matched(1, std::chrono::seconds(20))) {
    std::printf("not matched\n");
    return 4;
  }
  std::vector<double> us;
  for (int i = 0; i < kRounds; ++i) {
    protocol::Job j;
    j.job_id = "job" + std::to_string(i);
    j.state = protocol::JobState::kAssigned;
    j.attempt = 1;
    j.worker_id = "w";
    const auto t0 = Clock::now();
    w.write(j);
    bool got = false;
    while (!got && Clock::now() - t0 < std::chrono::seconds(2)) {
      r.wait_for_data(std::chrono::milliseconds(100));
      for (const auto& pr : r.take_data()) got = got || pr.job_id == j.job_id;
    }
    if (!got) {
      std::printf("no answer to %s\n", j.job_id.c_str());
      return 5;
    }
    us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
  }
  std::sort(us.begin(), us.end());
  std::printf("median_us %f p90_us %f\n", us[us.size() / 2], us[us.size() * 9 / 10]);
  return 0;
}

int run_child_role(const std::string& role) {
  const auto domain = static_cast<uint32_t>(std::stoul(setting("DOMAIN")));
  dds::Participant p(domain, setting("CONFIG"));
  if (role == "dataset-writer") return dataset_writer(p, std::stoul(setting("BYTES")));
  if (role == "dataset-reader") return dataset_reader(p, std::stoul(setting("BYTES")));
  if (role == "latency-worker") return latency_worker(p);
  if (role == "latency-coordinator") return latency_coordinator(p);
  return 91;
}

// Before main: a child started by NsChild enters its namespace, runs its role
// and exits, never reaching GoogleTest.
const int kChildHook = [] {
  const char* role = std::getenv("TOM_NETNS_CHILD");
  if (role == nullptr) return 0;
  enter(setting("NS"));
  int code = 100;
  try {
    code = run_child_role(role);
  } catch (const std::exception& e) {
    std::printf("exception %s\n", e.what());
  }
  std::fflush(stdout);
  std::_Exit(code);
}();

std::string unicast_xml(const dds::UnicastConfig& base, int hosts) {
  dds::UnicastConfig cfg = base;
  for (int i = 0; i < hosts; ++i) cfg.peers.push_back(Hosts::ip(i));
  cfg.interface = "eth0";
  return dds::unicast_config(cfg);
}

struct Transfer {
  double write_s = 0, read_s = 0;
  bool ok = false;
  std::string detail;
};

// pki: a make-pki.sh folder with identities h0 and h1 for DDS Security; empty: none.
Transfer move_dataset(Hosts& hosts, uint32_t domain, const dds::UnicastConfig& base, size_t size,
                      const std::string& hash, const std::string& pki = {}) {
  auto settings = [&](const char* identity) {
    std::string config = unicast_xml(base, 2);
    if (!pki.empty())
      config = dds::join_configs(
          {config, dds::security_config(dds::security_files(pki + "/" + identity))});
    return std::map<std::string, std::string>{
        {"DOMAIN", std::to_string(domain)}, {"CONFIG", config}, {"BYTES", std::to_string(size)}};
  };
  NsChild reader(hosts.host(1), "dataset-reader", settings("h1"));
  NsChild writer(hosts.host(0), "dataset-writer", settings("h0"));
  Transfer t;
  const int rr = reader.wait(90);
  const int wr = writer.wait(40);
  const std::string ro = reader.output(), wo = writer.output();
  t.detail = "reader (exit " + std::to_string(rr) + "): " + ro + "writer (exit " +
             std::to_string(wr) + "): " + wo;
  std::istringstream rs(ro), ws(wo);
  std::string k1, k2, k3, h;
  uint32_t chunks = 0;
  rs >> k1 >> chunks >> k2 >> h >> k3 >> t.read_s;
  ws >> k1 >> t.write_s;
  t.ok = rr == 0 && wr == 0 && h == hash;
  return t;
}

TEST(SlowNetns, A45MBDatasetMovesBetweenTwoHostsWithItsChecksumIntact) {
  SKIP_WITHOUT_NETNS();
  Hosts hosts("data", 2);
  // The 300-map training set of the paper campaign is about 45 MB.
  const size_t size = 45u << 20;
  const std::string hash = workers::content_hash(synthetic_dataset(size, 1));
  const double mb = static_cast<double>(size) / 1e6;

  // The shipped settings (deploy/cyclonedds-unicast.xml.in), then 64 kB
  // datagrams for comparison (docs/deploy.md: why the first is the default).
  struct Variant {
    const char* name;
    dds::UnicastConfig cfg;
  } variants[2];
  variants[0].name = "default 14720 B datagrams, 1344 B fragments";
  variants[1].name = "65000 B datagrams, 64000 B fragments";
  variants[1].cfg.max_message_size = 65000;
  variants[1].cfg.fragment_size = 64000;
  uint32_t domain = kDomains[0];  // and kDomains[1]
  for (const Variant& v : variants) {
    const Transfer t = move_dataset(hosts, domain++, v.cfg, size, hash);
    ASSERT_TRUE(t.ok) << v.name << ": " << t.detail;
    std::printf("[ measured ] %s: %.1f MB in %.2f s written+acked (%.0f MB/s), %.2f s read\n",
                v.name, mb, t.write_s, mb / t.write_s, t.read_s);
  }
  // With DDS Security (every fragment AES-GCM encrypted and authenticated).
  const std::string pki = e2e::fresh_dir("netns_pki") + "/pki";
  ASSERT_EQ(std::system((std::string(TOM_SOURCE_DIR) + "/deploy/security/make-pki.sh --ca " + pki +
                         "-ca " + pki + " h0:worker h1:worker >/dev/null")
                            .c_str()),
            0);
  const Transfer t = move_dataset(hosts, kDomains[3], dds::UnicastConfig{}, size, hash, pki);
  ASSERT_TRUE(t.ok) << "secure: " << t.detail;
  std::printf("[ measured ] default settings + DDS Security: %.1f MB in %.2f s (%.0f MB/s)\n", mb,
              t.write_s, mb / t.write_s);
}

// ---------------------------------------------------------------------------
// Job assignment latency: the coordinator's Job write to the worker's first
// Progress, across two hosts (what the assignment protocol costs on the wire).

TEST(SlowNetns, JobAssignmentRoundTripAcrossHostsIsMeasured) {
  SKIP_WITHOUT_NETNS();
  Hosts hosts("lat", 2);
  const std::map<std::string, std::string> settings{
      {"DOMAIN", kDomains.arg(2)}, {"CONFIG", unicast_xml(dds::UnicastConfig{}, 2)}};
  NsChild worker(hosts.host(1), "latency-worker", settings);
  NsChild coord(hosts.host(0), "latency-coordinator", settings);
  const int cr = coord.wait(90);
  const std::string co = coord.output();
  ASSERT_EQ(cr, 0) << co;
  EXPECT_EQ(worker.wait(10), 0) << worker.output();
  std::istringstream in(co);
  std::string k1, k2;
  double med = 0, p90 = 0;
  in >> k1 >> med >> k2 >> p90;
  std::printf(
      "[ measured ] Job write -> worker's Progress back, across hosts: median %.0f us, "
      "90%% %.0f us (%d rounds)\n",
      med, p90, kRounds);
  EXPECT_GT(med, 0);
}

// deploy/cyclonedds-multicast.xml: hosts on one segment find each other with
// no peer list at all (the bridge forwards multicast like a switch).
TEST(SlowNetns, MulticastFileFindsTheOtherHostWithoutAPeerList) {
  SKIP_WITHOUT_NETNS();
  Hosts hosts("mcast", 2);
  const std::map<std::string, std::string> settings{
      {"DOMAIN", kDomains.arg(5)},
      {"CONFIG",
       dds::config_file(std::string(TOM_SOURCE_DIR) + "/deploy/cyclonedds-multicast.xml")}};
  NsChild worker(hosts.host(1), "latency-worker", settings);
  NsChild coord(hosts.host(0), "latency-coordinator", settings);
  const int cr = coord.wait(90);
  const std::string co = coord.output();
  ASSERT_EQ(cr, 0) << co;
  EXPECT_EQ(worker.wait(10), 0) << worker.output();
}

// ---------------------------------------------------------------------------
// A campaign over three hosts; one worker's cable is pulled mid-job.

// A bigger-than-tiny campaign (16 trainer jobs of 10 epochs), so the campaign
// is still running when the cut worker comes back with its late result (with
// 3 epochs an idle machine finished the other 15 jobs within the 8 s cut).
std::string write_campaign(const std::string& dir) {
  const std::string path = dir + "/netns.toml";
  std::ofstream(path) << "name = \"netns\"\nroot_seed = 5\n\n[grid]\nmaps = [2, 3]\n"
                         "lr = [0.001]\nseed = [1, 2, 3, 4]\narch = [\"bel\", \"nobel\"]\n"
                         "test_agents = [250]\n\n[planner]\ntrajectories = 4\ntest_maps = 2\n\n"
                         "[training]\nmax_epochs = 10\nmin_epochs = 10\npatience = 10\n"
                         "milestones = [5]\nvalidation_maps = 1\n";
  return path;
}

struct Snapshot {
  std::string worker, job;
};

bool running_trainer(const std::string& db, Snapshot* s) {
  if (!fs::exists(db)) return false;
  try {
    auto ledger = coord::Ledger::open_existing(db);
    // Planners done first: a cut host that is still matched holds up reliable
    // dataset writers until its participant lease ends (docs/deploy.md).
    for (const auto& j : ledger->jobs())
      if (j.kind == coord::JobKind::kPlan && j.state != coord::JobState::kDone) return false;
    for (const auto& j : ledger->jobs_in_state(coord::JobState::kRunning))
      if (j.kind == coord::JobKind::kTrain) {
        s->worker = j.worker;
        s->job = j.id;
        return true;
      }
  } catch (const std::exception&) {
  }
  return false;
}

std::optional<coord::JobRecord> job_of(const std::string& db, const std::string& id) {
  try {
    return coord::Ledger::open_existing(db)->job(id);
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

TEST(SlowNetns, CutWorkerLinkMovesTheJobAndItsLateResultIsDroppedAsDuplicate) {
  SKIP_WITHOUT_NETNS();
  Hosts hosts("camp", 4);  // 0 coordinator, 1 and 2 workers, 3 watches
  const std::string dir = e2e::fresh_dir("netns_campaign");
  const std::string db = dir + "/ledger.sqlite";
  const std::string campaign = write_campaign(dir);
  const std::string peers = hosts.peers(4);
  const std::string domain = kDomains.arg(4);
  // The coordinator reads deploy/cyclonedds-unicast.xml.in, filled in as
  // docs/deploy.md says, through CYCLONEDDS_URI; the workers use --peers.
  std::string xml = e2e::slurp(std::string(TOM_SOURCE_DIR) + "/deploy/cyclonedds-unicast.xml.in");
  std::string peer_xml;
  for (int i = 0; i < 4; ++i) peer_xml += "<Peer Address=\"" + Hosts::ip(i) + "\"/>";
  for (size_t k; (k = xml.find("@INTERFACE@")) != std::string::npos;) xml.replace(k, 11, "eth0");
  for (size_t k; (k = xml.find("@PEERS@")) != std::string::npos;) xml.replace(k, 7, peer_xml);
  std::ofstream(dir + "/cyclonedds.xml") << xml;
  NsProcess coord(hosts.host(0),
                  {"coordinator", campaign, "--db", db, "--domain", domain, "--lease", "6"},
                  dir + "/coord.log", {"CYCLONEDDS_URI=file://" + dir + "/cyclonedds.xml"});
  std::vector<std::unique_ptr<NsProcess>> workers;
  for (int i = 1; i <= 2; ++i)
    workers.push_back(std::make_unique<NsProcess>(
        hosts.host(i),
        std::vector<std::string>{"worker", "--domain", domain, "--peers", peers, "--interface",
                                 "eth0", "--slots", "1", "--id", "w" + std::to_string(i), "--cache",
                                 dir + "/cache-" + std::to_string(i)},
        dir + "/w" + std::to_string(i) + ".log"));

  // A third place watches the campaign live over DDS.
  NsProcess monitor(hosts.host(3),
                    {"monitor", "--domain", domain, "--peers", peers, "--interface", "eth0",
                     "--once", "--seconds", "4"},
                    dir + "/monitor.log");

  Snapshot cut;
  ASSERT_TRUE(eventually(120, [&] { return running_trainer(db, &cut); })) << coord.log();
  ASSERT_TRUE(cut.worker == "w1" || cut.worker == "w2") << cut.worker;
  const int victim = cut.worker == "w1" ? 1 : 2;
  const std::string other = victim == 1 ? "w2" : "w1";
  NsProcess& vp = *workers[static_cast<size_t>(victim - 1)];
  const auto attempt_before = job_of(db, cut.job)->attempt;
  hosts.link(victim, false);
  const auto t_cut = Clock::now();

  // Cut off for longer than the job lease (6 s) and the worker liveliness
  // lease (5 s), but less than the participant lease (30 s, so reliable
  // traffic resumes where it stopped): the job must move to the other worker
  // and finish there, while the cut worker finishes its own attempt.
  const std::string finished_line =
      "job " + cut.job + " attempt " + std::to_string(attempt_before) + " finished";
  const bool reassigned = eventually(25, [&] {
    const auto j = job_of(db, cut.job);
    return j && j->attempt > attempt_before;
  });
  const double reassigned_s = std::chrono::duration<double>(Clock::now() - t_cut).count();
  const bool moved = reassigned && eventually(25 - reassigned_s, [&] {
                       const auto j = job_of(db, cut.job);
                       return j && j->state == coord::JobState::kDone && j->worker == other;
                     });
  const bool victim_done =
      eventually(25 - std::chrono::duration<double>(Clock::now() - t_cut).count(),
                 [&] { return vp.log().find(finished_line) != std::string::npos; });
  eventually(8, [&] { return Clock::now() - t_cut > std::chrono::seconds(8); });
  hosts.link(victim, true);
  const auto t_up = Clock::now();
  ASSERT_TRUE(moved) << "the job did not move to " << other << "\n" << coord.log();
  ASSERT_TRUE(victim_done) << "the cut worker did not finish its attempt\n" << vp.log();

  // Back online, the cut worker re-sends its result; the coordinator drops it.
  const bool dropped = eventually(60, [&] {
    const auto j = job_of(db, cut.job);
    return j && j->duplicates >= 1;
  });
  std::printf(
      "[ measured ] cable pulled -> job re-assigned %.1f s; cable back -> late result "
      "counted as duplicate %.1f s\n",
      reassigned_s, std::chrono::duration<double>(Clock::now() - t_up).count());
  ASSERT_EQ(coord.wait(180), 0) << coord.log();
  EXPECT_TRUE(dropped) << "the late result never arrived\n" << coord.log() << vp.log();

  auto ledger = coord::Ledger::open_existing(db);
  std::map<std::string, int> results;
  for (const auto& r : ledger->results()) ++results[r.job];
  for (const auto& j : ledger->jobs()) {
    EXPECT_EQ(j.state, coord::JobState::kDone) << j.id;
    EXPECT_EQ(results[j.id], 1) << j.id;
  }
  const auto rec = ledger->job(cut.job);
  ASSERT_TRUE(rec);
  EXPECT_GT(rec->attempt, attempt_before);
  EXPECT_EQ(rec->worker, other);
  EXPECT_EQ(ledger->result(cut.job)->attempt, rec->attempt);
  EXPECT_GE(ledger->counts().duplicates, 1);
  ASSERT_EQ(monitor.wait(30), 0) << monitor.log();
  const std::string seen = monitor.log();
  EXPECT_NE(seen.find("campaign netns"), std::string::npos) << seen;
  EXPECT_NE(seen.find("w1"), std::string::npos) << seen;
  EXPECT_NE(seen.find("w2"), std::string::npos) << seen;
  // The cut worker had lost its liveliness while cut off.
  EXPECT_NE(coord.log().find("worker " + cut.worker + " lost its liveliness"), std::string::npos)
      << coord.log();
}

}  // namespace
}  // namespace tom
