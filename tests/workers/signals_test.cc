// Every long-running or waiting command ends on SIGINT/SIGTERM within a
// second, in each state it can wait in: nothing on the domain (no campaign,
// no coordinator, no workers), discovery towards peers that never answer, a
// DDS Security handshake with a participant of another CA, and running jobs.
// `monitor --once --seconds N` ends after N seconds in all of them. Real
// tomsweep processes on loopback, DDS domains kSignals. Slow: each test
// starts several processes (seconds each on a loaded machine).
//
// Timing: the commands promise one second (workers/cli/signals.h: 0.8 s grace);
// the tests allow 2.5 s, so a loaded CI machine cannot fail them, and print
// what they measured.
#include <signal.h>
#include <sys/wait.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "tests/workers/domains.h"
#include "tests/workers/e2e_util.h"

namespace tom {
namespace {

// This file's DDS domain ids (tests/workers/domains.h).
constexpr tom::test_domains::Range kDomains = tom::test_domains::kSignals;

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using e2e::eventually;
using e2e::Process;

constexpr double kBound = 2.5;  // generous: the promise is 1 s
const std::string kMakePki = std::string(TOM_SOURCE_DIR) + "/deploy/security/make-pki.sh";
// TEST-NET-1 (RFC 5737): never routed, so discovery towards it never answers.
const std::string kSilentPeers = "192.0.2.1,192.0.2.2";

// True while process `pid` exists and is not a zombie.
bool alive(pid_t pid) {
  const std::string stat = e2e::slurp("/proc/" + std::to_string(pid) + "/stat");
  const size_t paren = stat.rfind(')');
  return paren != std::string::npos && paren + 2 < stat.size() && stat[paren + 2] != 'Z';
}

// Sends `sig` to `p` and returns the seconds until it exited (kBound * 4 if
// it did not), its exit code in *code (-2: killed by a signal).
double stop(Process& p, int sig, int* code) {
  const auto t0 = Clock::now();
  ::kill(p.pid(), sig);
  *code = p.wait(kBound * 4);
  return *code == -1 ? kBound * 4 : std::chrono::duration<double>(Clock::now() - t0).count();
}

// Log lines that say a command is in its waiting loop (starting a process
// that loads LibTorch takes seconds on a loaded machine).
const char* kMonitorUp = "tomsweep monitor, DDS domain";
const char* kWorkerUp = " slot(s), roles";
const char* kCoordinatorUp = "campaign 'tiny'";

// Starts `args`, waits until its log shows `up`, lets it sit in its waiting
// state for a second, then checks that SIGINT and (on a second process)
// SIGTERM each end it within kBound with `expect_code`.
void expect_stops_on_signals(const std::string& what, const std::vector<std::string>& args,
                             const std::string& dir, int expect_code, const std::string& up) {
  for (int sig : {SIGINT, SIGTERM}) {
    const std::string name = sig == SIGINT ? "INT" : "TERM";
    Process p(args, dir + "/" + what + "-" + name + ".log");
    ASSERT_TRUE(eventually(60, [&] { return p.log().find(up) != std::string::npos; }))
        << what << ": never got going\n"
        << p.log();
    std::this_thread::sleep_for(std::chrono::seconds(1));
    ASSERT_EQ(p.wait(0), -1) << what << ": exited before the signal\n" << p.log();
    int code = 0;
    const double s = stop(p, sig, &code);
    std::printf("[ measured ] %s: SIG%s -> exit %d after %.2f s\n", what.c_str(), name.c_str(),
                code, s);
    std::fflush(stdout);  // before the next fork copies the buffer
    EXPECT_LT(s, kBound) << what << " SIG" << name << "\n" << p.log();
    EXPECT_EQ(code, expect_code) << what << " SIG" << name << "\n" << p.log();
  }
}

// `monitor ... --once --seconds 1` prints a view and ends with code 0: had
// its deadline passed inside the process, the watchdog would have ended it
// with code 1 and no view. The wall-time bound only catches a hang: starting
// the binary (loading LibTorch's libraries) took up to 20 s on a machine
// loaded with other builds.
void expect_once_ends(const std::string& what, std::vector<std::string> args,
                      const std::string& dir) {
  args.insert(args.end(), {"--once", "--seconds", "1"});
  const auto t0 = Clock::now();
  Process p(args, dir + "/" + what + "-once.log");
  const int code = p.wait(60);
  const double s = std::chrono::duration<double>(Clock::now() - t0).count();
  std::printf("[ measured ] %s: --once --seconds 1 -> exit %d after %.2f s\n", what.c_str(), code,
              s);
  std::fflush(stdout);  // before the next fork copies the buffer
  EXPECT_EQ(code, 0) << what << "\n" << p.log();
  EXPECT_NE(code, -1) << what << ": still running after 60 s\n" << p.log();
  EXPECT_NE(p.log().find("tomsweep monitor, DDS domain"), std::string::npos) << p.log();
}

TEST(SlowSignals, MonitorEndsOnASignalAndOnItsDeadlineWithNothingOnTheDomain) {
  const std::string dir = e2e::fresh_dir("sig_monitor_empty");
  const std::vector<std::string> args{"monitor", "--domain", kDomains.arg(0), "--dds-config",
                                      "local"};
  expect_stops_on_signals("monitor (no campaign)", args, dir, 0, kMonitorUp);
  expect_once_ends("monitor (no campaign)", args, dir);
}

TEST(SlowSignals, MonitorEndsOnASignalAndOnItsDeadlineWhilePeersNeverAnswer) {
  const std::string dir = e2e::fresh_dir("sig_monitor_peers");
  const std::vector<std::string> args{"monitor", "--domain", kDomains.arg(1), "--peers",
                                      kSilentPeers};
  expect_stops_on_signals("monitor (discovery)", args, dir, 0, kMonitorUp);
  expect_once_ends("monitor (discovery)", args, dir);
}

TEST(SlowSignals, WorkerEndsOnASignalWithNoCoordinatorAndWhilePeersNeverAnswer) {
  const std::string dir = e2e::fresh_dir("sig_worker");
  expect_stops_on_signals("worker (no campaign)",
                          e2e::worker_args(kDomains.arg(2), dir + "/cache1"), dir, 0, kWorkerUp);
  expect_stops_on_signals("worker (discovery)",
                          {"worker", "--domain", kDomains.arg(2), "--peers", kSilentPeers,
                           "--slots", "1", "--cache", dir + "/cache2"},
                          dir, 0, kWorkerUp);
}

TEST(SlowSignals, CoordinatorEndsOnASignalWithNoWorkersAndWhilePeersNeverAnswer) {
  const std::string dir = e2e::fresh_dir("sig_coord");
  // Stopped before the campaign is complete: exit 1 ("did not complete").
  expect_stops_on_signals(
      "coordinator (no workers)",
      e2e::coordinator_args(dir + "/a.sqlite", kDomains.arg(3), e2e::kTiny, "30"), dir, 1,
      kCoordinatorUp);
  expect_stops_on_signals("coordinator (discovery)",
                          {"coordinator", e2e::kTiny, "--db", dir + "/b.sqlite", "--domain",
                           kDomains.arg(3), "--peers", kSilentPeers},
                          dir, 1, kCoordinatorUp);
}

TEST(SlowSignals, WorkerAndCoordinatorEndOnASignalWhileJobsRunAndTheJobsAreHandedOn) {
  const std::string dir = e2e::fresh_dir("sig_running");
  const std::string db = dir + "/ledger.sqlite";
  Process coord(e2e::coordinator_args(db, kDomains.arg(4), e2e::kTiny, "30"), dir + "/coord.log");
  auto worker = [&](const std::string& name) {
    return std::make_unique<Process>(
        std::vector<std::string>{"worker", "--domain", kDomains.arg(4), "--dds-config", "local",
                                 "--slots", "1", "--id", name, "--cache", dir + "/" + name},
        dir + "/" + name + ".log");
  };
  auto w1 = worker("w1");
  ASSERT_TRUE(eventually(60, [&] { return w1->log().find("starting") != std::string::npos; }))
      << w1->log() << coord.log();
  for (int sig : {SIGTERM, SIGINT}) {
    auto w2 = worker(sig == SIGTERM ? "w2" : "w3");
    ASSERT_TRUE(eventually(60, [&] { return w2->log().find("starting") != std::string::npos; }))
        << w2->log() << coord.log();
    int code = 0;
    const double s = stop(*w2, sig, &code);
    std::printf("[ measured ] worker (running a job): SIG%s -> exit %d after %.2f s\n",
                sig == SIGINT ? "INT" : "TERM", code, s);
    std::fflush(stdout);  // before the next fork copies the buffer
    EXPECT_LT(s, kBound) << w2->log();
    EXPECT_EQ(code, 0) << w2->log();
  }
  // Both stopped workers withdrew: their jobs went back to the queue at once,
  // not after a lease.
  EXPECT_TRUE(eventually(10, [&] {
    const std::string log = coord.log();
    return log.find("worker w2 lost its liveliness") != std::string::npos &&
           log.find("worker w3 lost its liveliness") != std::string::npos;
  })) << coord.log();
  int code = 0;
  const double s = stop(coord, SIGTERM, &code);
  std::printf("[ measured ] coordinator (jobs running): SIGTERM -> exit %d after %.2f s\n", code,
              s);
  std::fflush(stdout);  // before the next fork copies the buffer
  EXPECT_LT(s, kBound) << coord.log();
  EXPECT_EQ(code, 1) << coord.log();
  EXPECT_LT(stop(*w1, SIGTERM, &code), kBound) << w1->log();
}

TEST(SlowSignals, RunEndsOnASignalAndTakesItsWorkersWithIt) {
  const std::string dir = e2e::fresh_dir("sig_run");
  for (int sig : {SIGINT, SIGTERM}) {
    const std::string out = dir + (sig == SIGINT ? "/int" : "/term");
    Process run({"run", e2e::kTiny, "--workers", "2", "--domain", kDomains.arg(5), "--out", out},
                out + ".log");
    std::vector<pid_t> workers;
    ASSERT_TRUE(eventually(30, [&] {
      std::string kids = e2e::slurp("/proc/" + std::to_string(run.pid()) + "/task/" +
                                    std::to_string(run.pid()) + "/children");
      workers.clear();
      std::istringstream in(kids);
      pid_t k;
      while (in >> k) workers.push_back(k);
      return workers.size() == 2;
    })) << run.log();
    std::this_thread::sleep_for(std::chrono::seconds(2));
    int code = 0;
    const double s = stop(run, sig, &code);
    std::printf("[ measured ] run: SIG%s -> exit %d after %.2f s\n", sig == SIGINT ? "INT" : "TERM",
                code, s);
    std::fflush(stdout);  // before the next fork copies the buffer
    EXPECT_LT(s, kBound) << run.log();
    EXPECT_EQ(code, 1) << run.log();
    for (pid_t w : workers)
      EXPECT_TRUE(eventually(kBound, [&] { return !alive(w); }))
          << "worker process " << w << " outlived run";
  }
}

TEST(SlowSignals, StatusWaitingForALockedLedgerEndsOnASignal) {
  if (std::system("command -v sqlite3 >/dev/null") != 0) GTEST_SKIP() << "sqlite3 not installed";
  const std::string dir = e2e::fresh_dir("sig_status");
  const std::string db = dir + "/ledger.sqlite";
  {
    Process c(e2e::coordinator_args(db, kDomains.arg(6), e2e::kTiny, "30"), dir + "/coord.log");
    ASSERT_TRUE(eventually(30, [&] { return c.log().find("new campaign") != std::string::npos; }));
    c.terminate();
    ASSERT_NE(c.wait(10), -1);
  }
  // Another process holds the ledger's exclusive lock (until its stdin
  // closes): status waits in SQLite's busy handler.
  std::FILE* holder = popen(("sqlite3 '" + db + "' >/dev/null").c_str(), "w");
  ASSERT_NE(holder, nullptr);
  std::fputs("PRAGMA locking_mode=EXCLUSIVE;\nBEGIN EXCLUSIVE;\nUPDATE meta SET value = value;\n",
             holder);
  std::fflush(holder);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  for (int sig : {SIGINT, SIGTERM}) {
    Process st({"status", "--db", db}, dir + "/status.log");
    std::this_thread::sleep_for(std::chrono::milliseconds(1500));
    ASSERT_EQ(st.wait(0), -1) << "status did not wait for the lock\n" << st.log();
    int code = 0;
    const double s = stop(st, sig, &code);
    std::printf("[ measured ] status (ledger locked): SIG%s -> after %.2f s\n",
                sig == SIGINT ? "INT" : "TERM", s);
    std::fflush(stdout);  // before the next fork copies the buffer
    EXPECT_LT(s, kBound) << st.log();
    EXPECT_NE(code, 0) << st.log();
  }
  pclose(holder);
}

// DDS Security: a participant whose certificate comes from another CA keeps
// the handshake failing and retrying; every secure command still ends.
TEST(SlowSignals, SecureCommandsEndOnASignalDuringAFailingHandshake) {
  if (std::system("command -v openssl >/dev/null") != 0) GTEST_SKIP() << "openssl not installed";
  const std::string dir = e2e::fresh_dir("sig_secure");
  std::string out;
  ASSERT_EQ(e2e::sh(kMakePki + " --ca " + dir + "/ca " + dir + "/pki me:coordinator+worker", &out),
            0)
      << out;
  ASSERT_EQ(
      e2e::sh(kMakePki + " --ca " + dir + "/other-ca " + dir + "/other stranger:monitor", &out), 0)
      << out;
  const std::string me = dir + "/pki/me";
  Process stranger({"monitor", "--domain", kDomains.arg(7), "--dds-config", "local", "--secure",
                    dir + "/other/stranger"},
                   dir + "/stranger.log");
  expect_stops_on_signals(
      "monitor (secure)",
      {"monitor", "--domain", kDomains.arg(7), "--dds-config", "local", "--secure", me}, dir, 0,
      kMonitorUp);
  expect_once_ends(
      "monitor (secure)",
      {"monitor", "--domain", kDomains.arg(7), "--dds-config", "local", "--secure", me}, dir);
  expect_stops_on_signals("worker (secure)",
                          {"worker", "--domain", kDomains.arg(7), "--dds-config", "local",
                           "--secure", me, "--slots", "1", "--cache", dir + "/cache"},
                          dir, 0, kWorkerUp);
  expect_stops_on_signals(
      "coordinator (secure)",
      e2e::coordinator_args(dir + "/c.sqlite", kDomains.arg(7), e2e::kTiny, "30", {"--secure", me}),
      dir, 1, kCoordinatorUp);
  expect_stops_on_signals(
      "monitor (secure, discovery)",
      {"monitor", "--domain", kDomains.arg(7), "--peers", kSilentPeers, "--secure", me}, dir, 0,
      kMonitorUp);
  expect_once_ends(
      "monitor (secure, discovery)",
      {"monitor", "--domain", kDomains.arg(7), "--peers", kSilentPeers, "--secure", me}, dir);
}

}  // namespace
}  // namespace tom
