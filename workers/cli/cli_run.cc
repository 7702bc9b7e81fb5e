// tomsweep run / coordinator / worker: the orchestrator's commands (monitor
// is cli_monitor.cc).
#include <poll.h>
#include <signal.h>
#include <sys/eventfd.h>
#include <sys/prctl.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <thread>

#include <spdlog/spdlog.h>

#include "coordinator/adaptive/plan.h"
#include "coordinator/analysis/ledger_records.h"
#include "coordinator/analysis/report.h"
#include "coordinator/analysis/results.h"
#include "coordinator/campaign/campaign.h"
#include "coordinator/campaign/jobs.h"
#include "coordinator/ledger/ledger.h"
#include "sim/base/error.h"
#include "workers/cli/cli.h"
#include "workers/cli/signals.h"
#include "workers/dds/dds.h"
#include "workers/dds/dds_config.h"
#include "workers/nodes/coordinator_node.h"
#include "workers/nodes/worker_node.h"

namespace tom::workers {

namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

// How long the local workers of `run` have after SIGTERM before SIGKILL, all
// of them together: when the campaign has ended, and after a signal, when the
// whole command has kStopGrace (the rest of it closes the ledger and exits).
constexpr auto kWorkerStopWait = std::chrono::milliseconds(5000);
constexpr auto kWorkerStopWaitAfterSignal = std::chrono::milliseconds(400);
static_assert(kWorkerStopWaitAfterSignal < kStopGrace,
              "the workers' stop leaves part of the command's grace");
// Only where the kernel has no pidfd_open (Linux < 5.3): how often an exit
// is looked for instead.
constexpr auto kReapPoll = std::chrono::milliseconds(50);

// --peers, --interface, --secure: the multi-host options (docs/deploy.md).
void add_host_options(CLI::App* cmd, dds::HostOptions& h) {
  cmd->add_option("--peers", h.peers,
                  "Hosts of the campaign for unicast discovery: host1,host2,...");
  cmd->add_option("--interface", h.interface, "Network interface or address to use (with --peers)");
  cmd->add_option("--secure", h.secure, "DDS Security folder made by deploy/security/make-pki.sh");
}

std::string format_duration(double s) {
  char buf[64];
  if (s < 0) return "?";
  if (s < 90)
    std::snprintf(buf, sizeof buf, "%.0fs", s);
  else if (s < 5400)
    std::snprintf(buf, sizeof buf, "%.0fm%02.0fs", std::floor(s / 60), std::fmod(s, 60));
  else
    std::snprintf(buf, sizeof buf, "%.0fh%02.0fm", std::floor(s / 3600), std::fmod(s / 60, 60));
  return buf;
}

// One progress line from the ledger counts: done/running/pending and an ETA
// from the rate of finished jobs so far.
class ProgressLine {
 public:
  explicit ProgressLine(bool tty) : tty_(tty), start_(std::chrono::steady_clock::now()) {}
  void update(const coord::LedgerCounts& c) {
    const auto now = std::chrono::steady_clock::now();
    const double el = std::chrono::duration<double>(now - start_).count();
    const int done = c.by_state.at(coord::JobState::kDone),
              failed = c.by_state.at(coord::JobState::kFailed);
    const int running =
        c.by_state.at(coord::JobState::kRunning) + c.by_state.at(coord::JobState::kAssigned);
    const int pending = c.by_state.at(coord::JobState::kPending);
    if (first_done_ < 0) first_done_ = done;
    const int new_done = done - first_done_;
    const double eta = new_done > 0 ? el / new_done * (c.total - done - failed) : -1;
    char line[256];
    std::snprintf(line, sizeof line,
                  "jobs %d/%d done, %d running, %d pending, %d failed | %s elapsed, eta %s", done,
                  c.total, running, pending, failed, format_duration(el).c_str(),
                  format_duration(eta).c_str());
    if (tty_) {
      std::fprintf(stderr, "\r%-110s", line);
    } else if (now - last_ >= std::chrono::seconds(10) || (done + failed == c.total && !ended_)) {
      // A log file gets a line every 10 s, and the final state once.
      std::fprintf(stderr, "%s\n", line);
      last_ = now;
      ended_ = done + failed == c.total;
    }
    std::fflush(stderr);
  }
  void finish() {
    if (tty_) std::fputc('\n', stderr);
  }

 private:
  bool tty_;
  std::chrono::steady_clock::time_point start_, last_{};
  int first_done_ = -1;
  bool ended_ = false;
};

struct RunOptions {
  std::string campaign;
  int workers = 0;
  std::string db;
  std::string out;
  long domain = 0;
  double lease = 30;
  int max_attempts = 3;
  int max_lost = 10;
  uint64_t max_jobs = coord::kDefaultMaxJobs;
  bool no_report = false;
  bool verbose = false;
  dds::HostOptions host;
};

pid_t spawn_worker(const std::vector<std::string>& args) {
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("fork failed");
  if (pid == 0) {
    // Local workers die with `run`, even when it is killed with SIGKILL.
    prctl(PR_SET_PDEATHSIG, SIGTERM);
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv("/proc/self/exe", argv.data());
    _exit(127);
  }
  return pid;
}

// What `run` settled before any process starts.
struct RunPlan {
  coord::Campaign campaign;
  std::string out, db, campaign_id;
  int workers = 0;
};

// Checks the options and the campaign file (exit 2 before anything runs),
// creates the output folder and learns the campaign id from the ledger
// (refusing a changed spec). The caller holds the ledger lock.
RunPlan plan_run(const RunOptions& o) {
  check_domain(o.domain);
  RunPlan p{coord::load_campaign(o.campaign, o.max_jobs), "", "", "", 0};
  coord::check_job_count(p.campaign, o.max_jobs);
  p.out = o.out.empty() ? "runs/" + p.campaign.name : o.out;
  make_folder(p.out, "--out");
  p.db = o.db.empty() ? p.out + "/ledger.sqlite" : o.db;
  if (o.workers < 0 || o.workers > 256)
    throw InputError("--workers must be in [0, 256] (got " + std::to_string(o.workers) + ")");
  p.workers = o.workers > 0 ? o.workers
                            : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  return p;
}

std::string open_ledger_for_id(const RunPlan& p) {
  auto ledger = coord::Ledger::open(p.db, p.campaign.canonical());
  ledger->check_integrity();
  return campaign_id_of(*ledger);
}

// Ends the process with `code` if it is still alive kCampaignEndGrace from
// now (the campaign has ended; a frozen peer may stall the DDS teardown).
void arm_end_bound(int code) {
  static_assert(kCampaignEndGrace == std::chrono::seconds(6), "the message below says 6 s");
  exit_at(std::chrono::steady_clock::now() + kCampaignEndGrace, code,
          "still busy 6 s after the campaign ended (a peer does not acknowledge)");
}

// The log file of local worker `i`.
std::string worker_log(const std::string& out, size_t i) {
  return out + "/worker-" + std::to_string(i) + ".log";
}

// One `tomsweep worker` process per local worker, on `run`'s domain and network.
std::vector<pid_t> start_local_workers(const RunOptions& o, const RunPlan& p) {
  std::vector<std::string> net{"--dds-config", "local"};
  if (!o.host.peers.empty()) net = {"--peers", o.host.peers};
  if (!o.host.interface.empty()) net.insert(net.end(), {"--interface", o.host.interface});
  if (!o.host.secure.empty()) net.insert(net.end(), {"--secure", o.host.secure});
  std::vector<pid_t> children;
  for (int i = 0; i < p.workers; ++i) {
    std::vector<std::string> args{"tomsweep", "worker", "--domain", std::to_string(o.domain)};
    args.insert(args.end(), net.begin(), net.end());
    args.insert(args.end(),
                {"--slots", "1", "--campaign", p.campaign_id, "--cache", p.out + "/cache",
                 "--log-file", worker_log(p.out, static_cast<size_t>(i))});
    children.push_back(spawn_worker(args));
  }
  return children;
}

CoordinatorOptions run_coordinator_options(const RunOptions& o, const RunPlan& p) {
  CoordinatorOptions co;
  co.campaign_path = o.campaign;
  co.db = p.db;
  co.domain = static_cast<uint32_t>(o.domain);
  co.dds_config = dds::host_config(dds::local_config(), false, o.host);
  if (!o.host.secure.empty()) co.security_dir = dds::security_files(o.host.secure).dir;
  co.lease_s = o.lease;
  co.max_attempts = o.max_attempts;
  co.max_lost = o.max_lost;
  co.max_jobs = o.max_jobs;
  co.release_on_stop = true;
  return co;
}

// Why a worker ended, from the end of its log: its last "tomsweep: " line
// (main's one-line error: "tomsweep: I/O failure: DIR: no space left ..."),
// or "" if it wrote none.
std::string exit_reason(const std::string& log) {
  std::ifstream in(log, std::ios::binary);
  if (!in) return "";
  constexpr std::streamoff kTail = 64 << 10;  // the reason is the last line or close to it
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  in.seekg(size > kTail ? size - kTail : 0);
  std::string line, reason;
  while (std::getline(in, line))
    if (line.rfind("tomsweep: ", 0) == 0) reason = line;
  return reason;
}

std::string status_text(int status) {
  if (WIFEXITED(status)) return "exit code " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return std::string("signal ") + strsignal(WTERMSIG(status));
  return "status " + std::to_string(status);
}

// Reaps the local workers that have exited (their pid becomes -1), naming
// each one's reason from its log; returns how many are still alive.
int reap_workers(std::vector<pid_t>& children, const std::string& out) {
  int alive = 0;
  for (size_t i = 0; i < children.size(); ++i) {
    pid_t& p = children[i];
    if (p <= 0) continue;
    int status = 0;
    if (waitpid(p, &status, WNOHANG) == p) {
      const std::string log = worker_log(out, i);
      const std::string why = exit_reason(log);
      spdlog::warn("run: worker process {} exited ({}){}{} (log {})", p, status_text(status),
                   why.empty() ? "" : ": ", why, log);
      p = -1;
    } else {
      ++alive;
    }
  }
  return alive;
}

// Waits until one of `fds` is readable (a negative one is ignored).
void wait_readable(std::initializer_list<int> fds) {
  std::vector<pollfd> p;
  for (int fd : fds) p.push_back({fd, POLLIN, 0});
  while (::poll(p.data(), p.size(), -1) < 0 && errno == EINTR) {
  }
}

// The coordinator's outcome, or the error that ended it.
struct CoordinatorEnd {
  CampaignOutcome outcome = CampaignOutcome::kStopped;
  std::string failure;
  bool bad_input = false;
  bool io = false;  // an IoError (a full disk): main's "I/O failure:" line
};

// Runs the coordinator in this process until the campaign ends, a signal
// arrives (it stops the coordinator and the workers at once, not at the next
// tick) or every local worker has exited.
CoordinatorEnd coordinate(CoordinatorOptions co, std::vector<pid_t>& children,
                          const std::string& out) {
  ProgressLine progress(isatty(STDERR_FILENO) != 0);
  std::atomic<bool> stop{false};
  const int done_fd = ::eventfd(0, EFD_CLOEXEC);
  if (done_fd < 0) throw std::runtime_error(std::string("eventfd: ") + std::strerror(errno));
  std::thread relay([&, pids = children] {
    wait_readable({stop_fd(), done_fd});
    if (!stop_requested()) return;
    stop = true;
    for (pid_t p : pids) kill(p, SIGTERM);
  });
  co.on_tick = [&](const coord::LedgerCounts& c) {
    progress.update(c);
    if (reap_workers(children, out) == 0) {  // nothing can finish
      spdlog::error("run: every worker process has exited; stopping");
      stop = true;
    }
  };
  // The coordinator's teardown is bounded (exit 1 past it: no report was
  // written); what follows (stopping the local workers, the report) has
  // bounds of its own.
  co.on_end = [](bool) { arm_end_bound(1); };
  CoordinatorEnd end;
  try {
    end.outcome = run_coordinator(co, stop);
  } catch (const InputError& e) {
    end.failure = e.what();
    end.bad_input = true;
  } catch (const IoError& e) {
    end.failure = e.what();
    end.io = true;
  } catch (const std::exception& e) {
    end.failure = e.what();
  }
  exit_at(std::chrono::steady_clock::time_point::max(), 1, "");  // the coordinator is gone
  const uint64_t one = 1;
  ssize_t n = ::write(done_fd, &one, sizeof one);
  (void)n;
  relay.join();
  ::close(done_fd);
  progress.finish();
  return end;
}

// Reaps child `p` if it exits before `deadline`; true if it did. Woken by the
// exit itself (a pidfd), not by polling.
bool reap_by(pid_t p, Clock::time_point deadline) {
  const int fd = static_cast<int>(::syscall(SYS_pidfd_open, p, 0));
  bool reaped = false;
  for (;;) {
    const pid_t r = waitpid(p, nullptr, WNOHANG);
    reaped = r == p || (r < 0 && errno == ECHILD);  // ECHILD: reaped already
    if (reaped) break;
    const auto left = std::chrono::ceil<std::chrono::milliseconds>(deadline - Clock::now());
    if (left.count() <= 0) break;
    if (fd < 0) {
      std::this_thread::sleep_for(std::min<std::chrono::milliseconds>(left, kReapPoll));
      continue;
    }
    pollfd w{fd, POLLIN, 0};
    ::poll(&w, 1, static_cast<int>(left.count()));
  }
  if (fd >= 0) ::close(fd);
  return reaped;
}

// Stops the local workers: SIGTERM, then SIGKILL for those that outlast
// their common wait (kWorkerStopWait, or kWorkerStopWaitAfterSignal). A
// worker that needs longer loses nothing (its results wait in its outbox).
void stop_local_workers(std::vector<pid_t>& children) {
  for (pid_t p : children)
    if (p > 0) kill(p, SIGTERM);
  const auto deadline =
      Clock::now() + (stop_requested() ? kWorkerStopWaitAfterSignal : kWorkerStopWait);
  for (pid_t& p : children) {
    if (p <= 0) continue;
    if (!reap_by(p, deadline)) {
      kill(p, SIGKILL);
      waitpid(p, nullptr, 0);
    }
    p = -1;
  }
}

// The closing lines of `run` and its report; returns the exit code.
int finish_run(const RunOptions& o, const RunPlan& p, CampaignOutcome outcome) {
  auto ledger = coord::Ledger::open_existing(p.db);
  if (outcome == CampaignOutcome::kStopped) {
    // The workers stopped with us: what they held was interrupted, not
    // failed, and costs no attempt.
    const auto released = ledger->release_interrupted();
    if (!released.empty())
      std::fprintf(stderr, "tomsweep run: %zu interrupted job(s) back in the queue\n",
                   released.size());
  }
  const coord::LedgerCounts c = ledger->counts();
  std::fprintf(
      stderr,
      "tomsweep run: %s: %d/%d jobs done, %d failed, %d duplicate result(s) dropped, %d rejected\n",
      outcome == CampaignOutcome::kDone     ? "campaign complete"
      : outcome == CampaignOutcome::kFailed ? "campaign ended with failures"
                                            : "stopped",
      c.by_state.at(coord::JobState::kDone), c.total, c.by_state.at(coord::JobState::kFailed),
      c.duplicates, c.rejected);
  if (stop_requested()) {
    std::fprintf(stderr,
                 "tomsweep run: no report after a signal; `tomsweep report --db %s` makes it\n",
                 p.db.c_str());
    return 1;
  }
  auto records = coord::run_records(*ledger);
  const auto bounds = coord::bound_records(*ledger);
  if (!o.no_report && (!records.empty() || !bounds.empty())) {
    coord::ReportOptions ro;
    ro.title = "tomsweep report: " + p.campaign.name;
    ro.tables.paired = p.campaign.paired;
    ro.tables.alpha = p.campaign.alpha;
    coord::adapt_report(*ledger, records, ro);
    coord::run_report(records, bounds, p.out + "/report", ro, std::cout);
  }
  return outcome == CampaignOutcome::kDone ? 0 : 1;
}

int run_campaign(const RunOptions& o) {
  RunPlan p = plan_run(o);  // bad input: exit 2 before anything
  install_stop_signals(1);
  // The progress line is the interface; per-job log lines only on request
  // (warnings, such as expired leases, always show).
  if (!o.verbose) spdlog::set_level(spdlog::level::warn);
  const auto lock = coord::LedgerLock::acquire(p.db);  // one coordinator per ledger: exit 2
  // The ledger decides the campaign id; open it once here to learn it (and to
  // refuse a changed spec before any process starts).
  p.campaign_id = open_ledger_for_id(p);
  std::fprintf(
      stderr,
      "tomsweep run: campaign '%s' (%s), %d worker(s), DDS domain %ld on loopback, ledger %s\n",
      p.campaign.name.c_str(), p.campaign_id.c_str(), p.workers, o.domain, p.db.c_str());
  const CoordinatorOptions co = run_coordinator_options(o, p);  // bad --secure: exit 2 here
  std::vector<pid_t> children = start_local_workers(o, p);
  const CoordinatorEnd end = coordinate(co, children, p.out);
  stop_local_workers(children);
  if (!end.failure.empty()) {
    if (end.bad_input) throw InputError(end.failure);
    if (end.io) throw IoError(end.failure);
    throw std::runtime_error(end.failure);
  }
  return finish_run(o, p, end.outcome);
}

constexpr const char* kDdsConfigHelp =
    "auto (CYCLONEDDS_URI if set, else loopback), local (loopback), '' (CYCLONEDDS_URI), or a "
    "Cyclone XML file";

void add_run_command(CLI::App& app) {
  auto ro = std::make_shared<RunOptions>();
  CLI::App* run =
      app.add_subcommand("run", "Run a campaign: coordinator + local workers over DDS on loopback");
  run->add_option("campaign", ro->campaign, "Campaign file (TOML)")->required();
  run->add_option("--workers", ro->workers,
                  "Local worker processes, one slot each (0 = one per core)");
  run->add_option("--db", ro->db, "Ledger file (default OUT/ledger.sqlite)");
  run->add_option("--out", ro->out, "Output folder (default runs/<campaign name>)");
  run->add_option("--domain", ro->domain, "DDS domain id")->capture_default_str();
  run->add_option("--lease", ro->lease, "Seconds without progress before a job is re-assigned")
      ->capture_default_str();
  run->add_option("--max-attempts", ro->max_attempts, "Failed attempts before a job fails for good")
      ->capture_default_str();
  run->add_option("--max-lost", ro->max_lost,
                  "Times a job may be lost with its worker (no attempt used) before it fails")
      ->capture_default_str();
  run->add_option("--max-jobs", ro->max_jobs, "Refuse a campaign of more jobs (0 = no limit)")
      ->capture_default_str();
  run->add_flag("--no-report", ro->no_report, "Do not write the report folder");
  run->add_flag("-v,--verbose", ro->verbose, "Log every assignment and result of the coordinator");
  add_host_options(run, ro->host);
  run->callback([ro] {
    const int rc = run_campaign(*ro);
    if (rc != 0) throw std::runtime_error("the campaign did not complete");
  });
}

struct CoordCli {
  std::string campaign, db, config = "auto";
  long domain = 0;
  double lease = 30;
  int max_attempts = 3;
  int max_lost = 10;
  uint64_t max_jobs = coord::kDefaultMaxJobs;
  dds::HostOptions host;
};

void run_coordinator_cli(const CoordCli& cc) {
  check_domain(cc.domain);
  install_stop_signals(1);
  CoordinatorOptions co;
  co.campaign_path = cc.campaign;
  co.db = cc.db;
  co.domain = static_cast<uint32_t>(cc.domain);
  co.dds_config = dds::host_config(dds_config(cc.config), cc.config != "auto", cc.host);
  if (!cc.host.secure.empty()) co.security_dir = dds::security_files(cc.host.secure).dir;
  co.lease_s = cc.lease;
  co.max_attempts = cc.max_attempts;
  co.max_lost = cc.max_lost;
  co.max_jobs = cc.max_jobs;
  ProgressLine progress(isatty(STDERR_FILENO) != 0);
  co.on_tick = [&](const coord::LedgerCounts& c) { progress.update(c); };
  co.on_end = [](bool done) { arm_end_bound(done ? 0 : 1); };
  const CampaignOutcome out = run_coordinator(co, stop_requested());
  progress.finish();
  if (out != CampaignOutcome::kDone) throw std::runtime_error("the campaign did not complete");
}

void add_coordinator_command(CLI::App& app) {
  auto cc = std::make_shared<CoordCli>();
  CLI::App* coord_cmd =
      app.add_subcommand("coordinator", "Run the coordinator of a campaign (one DDS domain)");
  coord_cmd->add_option("campaign", cc->campaign, "Campaign file (TOML)")->required();
  coord_cmd->add_option("--db", cc->db, "Ledger file")->required();
  coord_cmd->add_option("--domain", cc->domain, "DDS domain id")->capture_default_str();
  coord_cmd->add_option("--dds-config", cc->config, kDdsConfigHelp);
  coord_cmd->add_option("--lease", cc->lease, "Lease in seconds")->capture_default_str();
  coord_cmd->add_option("--max-attempts", cc->max_attempts, "Failed attempts before a job fails")
      ->capture_default_str();
  coord_cmd
      ->add_option("--max-lost", cc->max_lost,
                   "Times a job may be lost with its worker (no attempt used) before it fails")
      ->capture_default_str();
  coord_cmd->add_option("--max-jobs", cc->max_jobs, "Refuse a campaign of more jobs (0 = no limit)")
      ->capture_default_str();
  add_host_options(coord_cmd, cc->host);
  coord_cmd->callback([cc] { run_coordinator_cli(*cc); });
}

struct WorkerCli {
  std::vector<std::string> roles{"plan", "train"};
  WorkerOptions o;
  long domain = 0;
  std::string config = "auto", log_file;
  dds::HostOptions host;
};

void run_worker_cli(WorkerCli& wc) {
  check_domain(wc.domain);
  wc.o.plan = wc.o.train = false;
  for (const auto& r : wc.roles) {
    if (r == "plan")
      wc.o.plan = true;
    else if (r == "train")
      wc.o.train = true;
    else
      throw InputError("--roles: unknown role '" + r + "' (valid: plan, train)");
  }
  if (!wc.log_file.empty()) {
    // Tried first on its own: a failed freopen closes stderr, and with it the
    // only place to say why.
    std::FILE* probe = std::fopen(wc.log_file.c_str(), "a");
    if (!probe)
      throw InputError("--log-file: cannot write '" + wc.log_file + "': " + std::strerror(errno));
    std::fclose(probe);
    std::FILE* f = std::freopen(wc.log_file.c_str(), "a", stderr);
    if (!f) throw InputError("--log-file: cannot write '" + wc.log_file + "'");
  }
  if (!wc.o.cache_dir.empty()) make_folder(wc.o.cache_dir, "--cache");
  wc.o.domain = static_cast<uint32_t>(wc.domain);
  wc.o.dds_config = dds::host_config(dds_config(wc.config), wc.config != "auto", wc.host);
  install_stop_signals(0);
  run_worker(wc.o, stop_requested());
}

void add_worker_command(CLI::App& app) {
  auto wc = std::make_shared<WorkerCli>();
  CLI::App* worker =
      app.add_subcommand("worker", "Run a worker that takes planner and trainer jobs from DDS");
  worker->add_option("--roles", wc->roles, "Job kinds to take: plan, train")->delimiter(',');
  worker->add_option("--slots", wc->o.slots, "Concurrent jobs (0 = one per core)")
      ->capture_default_str();
  worker->add_option("--domain", wc->domain, "DDS domain id")->capture_default_str();
  worker->add_option("--dds-config", wc->config, kDdsConfigHelp);
  worker->add_option("--cache", wc->o.cache_dir, "Cache folder: datasets, checkpoints, outbox");
  worker->add_option("--campaign", wc->o.campaign, "Serve only this campaign id");
  worker->add_option("--id", wc->o.id, "Worker id (default host:pid)");
  worker->add_option("--log-file", wc->log_file, "Append the log to this file instead of stderr");
  add_host_options(worker, wc->host);
  worker->callback([wc] { run_worker_cli(*wc); });
}

}  // namespace

void add_run_commands(CLI::App& app) {
  add_run_command(app);
  add_coordinator_command(app);
  add_worker_command(app);
}

}  // namespace tom::workers
