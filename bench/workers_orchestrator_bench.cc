// Orchestrator overhead, measured on real processes over loopback DDS:
// - bench/data/hundred.toml (101 jobs that cost milliseconds) with 2 workers:
//   coordinator overhead per job and assignment latency (assigned -> running,
//   i.e. coordinator write -> worker start -> first progress -> ledger);
// - tests/data/tiny.toml (the end-to-end campaign) with 2 workers: the share
//   of worker slot time spent inside jobs.
// Each benchmark runs its campaign once (a fresh ledger each time).
// Run: build/bench/workers_orchestrator_bench
#include <benchmark/benchmark.h>
#include <sqlite3.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "tests/workers/domains.h"

namespace {

// This file's DDS domain ids (tests/workers/domains.h).
constexpr tom::test_domains::Range kDomains = tom::test_domains::kOrchestratorBench;

const std::string kTomsweep = std::string(TOM_BINARY_DIR) + "/workers/tomsweep";

struct Attempt {
  double assigned, started, ended;
};

std::vector<Attempt> attempts(const std::string& db) {
  sqlite3* h = nullptr;
  std::vector<Attempt> out;
  if (sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) return out;
  sqlite3_stmt* st = nullptr;
  sqlite3_prepare_v2(h, "SELECT assigned, started, ended FROM attempts WHERE outcome = 'done'", -1,
                     &st, nullptr);
  while (st && sqlite3_step(st) == SQLITE_ROW)
    out.push_back(
        {sqlite3_column_double(st, 0), sqlite3_column_double(st, 1), sqlite3_column_double(st, 2)});
  sqlite3_finalize(st);
  sqlite3_close(h);
  return out;
}

// Runs `tomsweep run` on `campaign` and returns its wall time in seconds.
double run_campaign(const std::string& campaign, const std::string& out, int domain) {
  std::filesystem::remove_all(out);
  const std::string cmd = kTomsweep + " run " + campaign + " --workers 2 --no-report --out " + out +
                          " --domain " + std::to_string(domain) + " > " + out + ".log 2>&1";
  const auto t0 = std::chrono::steady_clock::now();
  if (std::system(cmd.c_str()) != 0) return -1;
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void BM_HundredTinyJobs(benchmark::State& state) {
  const std::string out = "/tmp/tomsweep_bench100_" + std::to_string(getpid());
  for (auto _ : state) {
    const double wall =
        run_campaign(std::string(TOM_SOURCE_DIR) + "/bench/data/hundred.toml", out, kDomains[0]);
    if (wall < 0) {
      state.SkipWithError("campaign failed; see the .log next to the output folder");
      return;
    }
    const auto a = attempts(out + "/ledger.sqlite");
    double latency = 0, busy = 0, first = 1e300, last = 0;
    for (const auto& x : a) {
      latency += x.started - x.assigned;
      busy += x.ended - x.started;
      first = std::min(first, x.assigned);
      last = std::max(last, x.ended);
    }
    const double n = static_cast<double>(a.size());
    state.counters["jobs"] = n;
    state.counters["wall_s"] = wall;
    state.counters["ledger_span_s"] = last - first;
    state.counters["assign_latency_ms"] = 1000.0 * latency / n;
    // Slot time not spent inside a job, per job: the orchestration's cost.
    state.counters["overhead_ms_per_job"] = 1000.0 * ((last - first) * 2 - busy) / n;
  }
  std::filesystem::remove_all(out);
}
BENCHMARK(BM_HundredTinyJobs)->Iterations(1)->Unit(benchmark::kSecond);

void BM_TinyCampaignUsefulShare(benchmark::State& state) {
  const std::string out = "/tmp/tomsweep_benchtiny_" + std::to_string(getpid());
  for (auto _ : state) {
    const double wall =
        run_campaign(std::string(TOM_SOURCE_DIR) + "/tests/data/tiny.toml", out, kDomains[1]);
    if (wall < 0) {
      state.SkipWithError("campaign failed");
      return;
    }
    const auto a = attempts(out + "/ledger.sqlite");
    double busy = 0, first = 1e300, last = 0;
    for (const auto& x : a) {
      busy += x.ended - x.started;
      first = std::min(first, x.assigned);
      last = std::max(last, x.ended);
    }
    state.counters["wall_s"] = wall;
    state.counters["useful_share_of_slot_time"] = busy / ((last - first) * 2);
    state.counters["useful_share_of_wall"] = busy / (wall * 2);
  }
  std::filesystem::remove_all(out);
}
BENCHMARK(BM_TinyCampaignUsefulShare)->Iterations(1)->Unit(benchmark::kSecond);

}  // namespace

BENCHMARK_MAIN();
