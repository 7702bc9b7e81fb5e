// Coordinator throughput with many workers (docs/performance.md "Coordinator").
//
// A real `tomsweep coordinator` process (its own ledger, DDS domain, loopback)
// runs a generated campaign of N tiny trainer jobs (plus the 2 planner jobs
// they depend on) against W fake workers: one DDS participant each, all in
// this process, one thread each. A fake worker speaks the real protocol
// (workers/nodes/worker_node.cc): it announces on tomsweep/Worker, takes the Job
// samples assigned to it, sends a "starting" Progress, the Result, and
// announces its free slot again (unregistering the Progress instance, as the
// worker does once an attempt ends); it re-sends unacknowledged results every
// 2 s and drops and unregisters them once the coordinator publishes the job
// done. Planner jobs
// run the real planner (a few milliseconds) and publish the real dataset; a
// trainer job returns at once with a result in the worker's payload format
// ({"train": {...}, "metrics": {"conditions": {}}}, what a diverged run sends).
//
// Per N it prints one line "coord_bench {json}" with:
//   jobs_per_s       sustained: trainer jobs acknowledged (done seen by their
//                    worker) between the 10% and the 90% mark, per second
//   overall_jobs_per_s  all trainer jobs / (last ack - first trainer assignment)
//   turnaround_p50/p99_ms  a worker's result sent -> its next assignment
//                    received (the coordinator's whole per-slot turnaround:
//                    take, commit, assign, publish)
//   deliver_p50/p99_ms     assignment sample written by the coordinator (its
//                    source timestamp) -> received by the worker
//   coord_cpu_s, coord_peak_rss_mb  getrusage of the coordinator process
//                    (wait4), user + system
//   ledger_mb, log_mb  ledger file (+ -wal) and results log at the end
// The coordinator's log goes to OUT/N/coord.log.
//
// Run: build/bench/workers_coordinator_bench [--jobs 1000,5000,20000]
//   [--workers 32] [--seed 1] [--domain 120] [--timeout 900]
//   [--tomsweep build/workers/tomsweep] [--out /tmp/tomsweep_coord_bench]
//   [--label NAME]
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "coordinator/campaign/jobs.h"
#include "sim/dataset.h"
#include "sim/episode_stats.h"
#include "tests/support/fake_worker.h"
#include "tests/workers/domains.h"
#include "workers/dds/dds.h"
#include "workers/nodes/dataset_cache.h"
#include "workers/protocol/protocol.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;
namespace dds = tom::dds;
namespace protocol = tom::protocol;

struct Options {
  std::string tomsweep = std::string(TOM_BINARY_DIR) + "/workers/tomsweep";
  std::vector<int> jobs{1000, 5000, 20000};
  int workers = 32;
  uint64_t seed = 1;
  int domain = tom::test_domains::kCoordinatorBench[0];  // 120
  double timeout_s = 900;
  std::string out = "/tmp/tomsweep_coord_bench";
  std::string label;
};

[[noreturn]] void usage_error(const std::string& why) {
  std::fprintf(stderr, "workers_coordinator_bench: %s\n", why.c_str());
  std::exit(2);
}

long parse_long(const std::string& flag, const std::string& v, long lo, long hi) {
  char* end = nullptr;
  const long x = std::strtol(v.c_str(), &end, 10);
  if (v.empty() || *end != '\0' || x < lo || x > hi)
    usage_error(flag + ": expected an integer in [" + std::to_string(lo) + ", " +
                std::to_string(hi) + "], got '" + v + "'");
  return x;
}

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage_error(a + ": needs a value");
      return argv[++i];
    };
    if (a == "--tomsweep") {
      o.tomsweep = value();
    } else if (a == "--jobs") {
      o.jobs.clear();
      std::stringstream ss(value());
      std::string part;
      while (std::getline(ss, part, ','))
        o.jobs.push_back(static_cast<int>(parse_long("--jobs", part, 1, 90000)));
      if (o.jobs.empty()) usage_error("--jobs: give at least one count");
    } else if (a == "--workers") {
      o.workers = static_cast<int>(parse_long(a, value(), 1, 100));
    } else if (a == "--seed") {
      o.seed = static_cast<uint64_t>(parse_long(a, value(), 1, 1L << 40));
    } else if (a == "--domain") {
      o.domain = static_cast<int>(parse_long(a, value(), 0, 230));
    } else if (a == "--timeout") {
      o.timeout_s = static_cast<double>(parse_long(a, value(), 1, 86400));
    } else if (a == "--out") {
      o.out = value();
    } else if (a == "--label") {
      o.label = value();
    } else {
      usage_error("unknown argument '" + a + "' (see the comment at the top of the source)");
    }
  }
  if (!fs::exists(o.tomsweep)) usage_error("--tomsweep: no such file '" + o.tomsweep + "'");
  return o;
}

// N trainer jobs (seeds 1..N) on one 2-map train set and one 1-agent test set.
std::string campaign_toml(int n, uint64_t root_seed) {
  std::ostringstream t;
  t << "# Generated by workers_coordinator_bench: " << n << " trainer jobs + 2 planner jobs.\n"
    << "name = \"coordbench" << n << "\"\nroot_seed = " << root_seed << "\n\n[grid]\n"
    << "maps = [2]\nlr = [0.001]\narch = [\"nobel\"]\ntest_agents = [1]\nseed = [";
  for (int i = 1; i <= n; ++i) t << (i > 1 ? "," : "") << i;
  t << "]\n\n[planner]\ntrajectories = 1\ntest_maps = 1\n\n[training]\n"
    << "max_epochs = 1\nmin_epochs = 1\npatience = 1\nmilestones = [2]\nvalidation_maps = 1\n";
  return t.str();
}

double seconds_since(Clock::time_point t0, Clock::time_point t) {
  return std::chrono::duration<double>(t - t0).count();
}

int64_t unix_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// What the fake workers saw, shared by their threads.
struct Observed {
  std::mutex mu;
  Clock::time_point t0 = Clock::now();
  std::vector<double> turnaround_ms, deliver_ms;
  std::vector<double> acks_s;              // trainer jobs: done seen by their worker
  double first_trainer_assignment_s = -1;  // since t0
  int planner_jobs = 0;
  std::string error;  // a fake worker's failure
};

class FakeWorker {
 public:
  FakeWorker(int index, uint32_t domain, const std::string& config, Observed& seen)
      : id_("bench:" + std::to_string(index)),
        seen_(seen),
        base_(domain, id_, config),
        t_progress_(base_.participant),
        t_result_(base_.participant),
        t_dataset_(base_.participant),
        w_progress_(base_.participant, t_progress_, protocol::qos::progress()),
        w_result_(base_.participant, t_result_, protocol::qos::result()),
        w_dataset_(base_.participant, t_dataset_, protocol::qos::dataset()),
        waitset_(base_.participant) {
    base_.me.host = "bench";
    base_.me.pid = getpid();
    base_.me.roles = {protocol::JobKind::kPlan, protocol::JobKind::kTrain};
    base_.me.version = "bench";
    waitset_.attach_data(base_.jobs(), 1);
  }

  void run(const std::atomic<bool>& stop) {
    try {
      loop(stop);
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> g(seen_.mu);
      if (seen_.error.empty()) seen_.error = id_ + ": " + e.what();
    }
  }

 private:
  void announce(bool busy) {
    base_.me.free_slots = busy ? 0 : 1;
    base_.announce();
  }

  void loop(const std::atomic<bool>& stop) {
    announce(false);
    auto last_resend = Clock::now();
    while (!stop) {
      waitset_.wait(std::chrono::milliseconds(100));
      for (auto& s : base_.jobs().take()) {
        if (!s.info.valid) continue;
        handle(s.data, s.info);
      }
      if (Clock::now() - last_resend >= std::chrono::seconds(2)) {
        last_resend = Clock::now();
        for (const auto& [job, r] : outbox_) w_result_.write(r);
        announce(false);
      }
    }
    base_.withdraw();
  }

  void handle(const protocol::Job& j, const dds::SampleInfo& info) {
    const auto now = Clock::now();
    if (j.state == protocol::JobState::kDone) {
      auto it = outbox_.find(j.job_id);
      if (it != outbox_.end()) {
        const bool trainer = it->second.dataset_id.empty();
        w_result_.unregister(it->second);  // as the real worker does (release)
        outbox_.erase(it);
        if (trainer) {
          std::lock_guard<std::mutex> g(seen_.mu);
          seen_.acks_s.push_back(seconds_since(seen_.t0, now));
        }
      }
      return;
    }
    if (j.worker_id != id_ || j.state != protocol::JobState::kAssigned) return;
    const std::string key = j.job_id + "#" + std::to_string(j.attempt);
    if (!ran_.insert(key).second) return;  // this attempt ran already
    const bool trainer = j.kind == protocol::JobKind::kTrain;
    {
      std::lock_guard<std::mutex> g(seen_.mu);
      if (trainer && last_was_trainer_)
        seen_.turnaround_ms.push_back(1000.0 * seconds_since(last_sent_, now));
      if (trainer && seen_.first_trainer_assignment_s < 0)
        seen_.first_trainer_assignment_s = seconds_since(seen_.t0, now);
      if (info.source_time_ns > 0)
        seen_.deliver_ms.push_back(static_cast<double>(unix_ns() - info.source_time_ns) / 1e6);
      if (!trainer) ++seen_.planner_jobs;
    }
    protocol::Progress p;
    p.job_id = j.job_id;
    p.attempt = j.attempt;
    p.worker_id = id_;
    p.campaign_id = j.campaign_id;
    p.loss = std::nan("");
    p.accuracy = std::nan("");
    p.message = "starting";
    w_progress_.write(p);
    announce(true);
    protocol::Result r;
    r.job_id = j.job_id;
    r.attempt = j.attempt;
    r.worker_id = id_;
    r.campaign_id = j.campaign_id;
    r.ok = true;
    const auto t_job = Clock::now();
    r.payload_json = (trainer ? trainer_payload(j) : planner_payload(j, r)).dump();
    r.run_seconds = seconds_since(t_job, Clock::now());
    w_result_.write(r);
    w_progress_.unregister(p);  // the attempt is over (the real worker's reap)
    outbox_[j.job_id] = r;
    last_sent_ = Clock::now();
    last_was_trainer_ = trainer;
    announce(false);
  }

  static json trainer_payload(const protocol::Job& j) {
    const json desc = json::parse(j.descriptor_json);
    return json{{"train",
                 {{"epochs", 0},
                  {"seed", desc.value("seed", 0)},
                  {"train_samples", 0},
                  {"diverged", {{"epoch", 0}, {"reason", "coordinator benchmark: no training"}}}}},
                {"metrics", {{"conditions", json::object()}}}};
  }

  // The real planner job: generate, publish the chunks, describe the dataset.
  json planner_payload(const protocol::Job& j, protocol::Result& r) {
    const json desc = json::parse(j.descriptor_json);
    const tom::sim::Dataset d = tom::sim::generate_dataset(tom::coord::dataset_settings(desc), 1);
    const std::vector<uint8_t> bytes = tom::sim::encode_dataset(d);
    const std::string hash = tom::workers::content_hash(bytes);
    const size_t chunk = tom::workers::kDatasetChunkBytes;
    const uint32_t n = static_cast<uint32_t>((bytes.size() + chunk - 1) / chunk);
    for (uint32_t i = 0; i < n; ++i) {
      protocol::Dataset c;
      c.dataset_id = j.job_id;
      c.chunk_index = i;
      c.campaign_id = j.campaign_id;
      c.total_chunks = n;
      c.total_bytes = bytes.size();
      c.content_hash = hash;
      const size_t begin = i * chunk, end = std::min(bytes.size(), begin + chunk);
      c.chunk.assign(bytes.begin() + static_cast<long>(begin),
                     bytes.begin() + static_cast<long>(end));
      w_dataset_.write(c);
    }
    w_dataset_.wait_for_acks(std::chrono::seconds(2));
    const tom::sim::EpisodeStats st = tom::sim::episode_stats(d).front();
    r.dataset_id = j.job_id;
    return json{{"dataset_id", j.job_id},     {"content_hash", hash},
                {"bytes", bytes.size()},      {"trajectories", st.trajectories},
                {"samples", st.samples},      {"mean_steps", st.mean_steps},
                {"reach_rate", st.reach_rate}};
  }

  std::string id_;
  Observed& seen_;
  tom::test::FakeWorker base_;  // participant, Worker announcement, Job reader
  dds::Topic<protocol::Progress> t_progress_;
  dds::Topic<protocol::Result> t_result_;
  dds::Topic<protocol::Dataset> t_dataset_;
  dds::Writer<protocol::Progress> w_progress_;
  dds::Writer<protocol::Result> w_result_;
  dds::Writer<protocol::Dataset> w_dataset_;
  dds::WaitSet waitset_;
  std::map<std::string, protocol::Result> outbox_;  // job -> result not yet acknowledged
  std::set<std::string> ran_;                       // "job#attempt"
  Clock::time_point last_sent_;
  bool last_was_trainer_ = false;
};

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return -1;
  std::sort(v.begin(), v.end());
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())));
  return v[i];
}

double file_mb(const std::string& path) {
  std::error_code ec;
  const auto n = fs::file_size(path, ec);
  return ec ? 0.0 : static_cast<double>(n) / (1024.0 * 1024.0);
}

double round3(double x) {
  return std::round(x * 1000.0) / 1000.0;
}

json run_one(const Options& o, int n) {
  const std::string dir = o.out + "/" + std::to_string(n);
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string campaign = dir + "/campaign.toml", db = dir + "/ledger.sqlite";
  std::ofstream(campaign) << campaign_toml(n, o.seed);
  const std::string config = dds::local_config();
  const std::string domain = std::to_string(o.domain);

  Observed seen;
  std::atomic<bool> stop{false};
  std::vector<std::unique_ptr<FakeWorker>> workers;
  for (int i = 0; i < o.workers; ++i)
    workers.push_back(
        std::make_unique<FakeWorker>(i, static_cast<uint32_t>(o.domain), config, seen));
  std::vector<std::thread> threads;
  for (auto& w : workers) threads.emplace_back([&stop, w = w.get()] { w->run(stop); });

  const std::string log = dir + "/coord.log";
  const auto t_start = Clock::now();
  const pid_t pid = fork();
  if (pid == 0) {
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (std::freopen(log.c_str(), "w", stderr)) dup2(STDERR_FILENO, STDOUT_FILENO);
    const std::vector<std::string> args{
        o.tomsweep,     "coordinator", campaign,  "--db", db,           "--domain", domain,
        "--dds-config", "local",       "--lease", "60",   "--max-jobs", "0"};
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(o.tomsweep.c_str(), argv.data());
    _exit(127);
  }
  int status = 0;
  struct rusage ru {};
  bool timed_out = false;
  for (;;) {
    const pid_t r = wait4(pid, &status, WNOHANG, &ru);
    if (r == pid) break;
    if (seconds_since(t_start, Clock::now()) > o.timeout_s) {
      timed_out = true;
      kill(pid, SIGKILL);
      wait4(pid, &status, 0, &ru);
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  const double wall = seconds_since(t_start, Clock::now());
  stop = true;
  for (auto& t : threads) t.join();
  workers.clear();

  json line;
  std::lock_guard<std::mutex> g(seen.mu);
  std::vector<double> acks = seen.acks_s;
  std::sort(acks.begin(), acks.end());
  const size_t done = acks.size();
  double sustained = -1, overall = -1;
  if (done >= 10) {
    const size_t a = done / 10, b = done * 9 / 10;
    if (acks[b] > acks[a]) sustained = static_cast<double>(b - a) / (acks[b] - acks[a]);
  }
  if (done > 0 && seen.first_trainer_assignment_s >= 0 &&
      acks.back() > seen.first_trainer_assignment_s)
    overall = static_cast<double>(done) / (acks.back() - seen.first_trainer_assignment_s);
  line["label"] = o.label;
  line["jobs"] = n;
  line["workers"] = o.workers;
  line["seed"] = o.seed;
  line["done"] = done;
  line["planner_jobs"] = seen.planner_jobs;
  line["exit"] = WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
  line["timeout"] = timed_out;
  line["wall_s"] = round3(wall);
  line["jobs_per_s"] = round3(sustained);
  line["overall_jobs_per_s"] = round3(overall);
  line["turnaround_p50_ms"] = round3(percentile(seen.turnaround_ms, 0.5));
  line["turnaround_p99_ms"] = round3(percentile(seen.turnaround_ms, 0.99));
  line["deliver_p50_ms"] = round3(percentile(seen.deliver_ms, 0.5));
  line["deliver_p99_ms"] = round3(percentile(seen.deliver_ms, 0.99));
  line["coord_cpu_s"] =
      round3(static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
             static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec) / 1e6);
  line["coord_peak_rss_mb"] = round3(static_cast<double>(ru.ru_maxrss) / 1024.0);
  line["ledger_mb"] = round3(file_mb(db) + file_mb(db + "-wal"));
  line["log_mb"] = round3(file_mb(db + ".results.jsonl"));
  double load[1] = {0};
  if (getloadavg(load, 1) == 1) line["load1"] = round3(load[0]);
  if (!seen.error.empty()) line["worker_error"] = seen.error;
  return line;
}

}  // namespace

int main(int argc, char** argv) {
  const Options o = parse(argc, argv);
  fs::create_directories(o.out);
  int bad = 0;
  for (int n : o.jobs) {
    const json line = run_one(o, n);
    std::printf("coord_bench %s\n", line.dump().c_str());
    std::fflush(stdout);
    if (line["timeout"].get<bool>() || line["exit"].get<int>() != 0 ||
        line["done"].get<size_t>() != static_cast<size_t>(n))
      ++bad;
  }
  return bad ? 1 : 0;
}
