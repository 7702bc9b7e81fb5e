// What an adaptive coordinator spends each time a job ends (docs/performance.md,
// "Adaptive campaigns"): it plans again from the trainer results. Before
// (2026-12-23) it reread and parsed every committed result each time; now it
// reads the new ones only (Ledger::results_after) and replans over the
// records it keeps. Both on a real ledger:
//   BM_RereadEveryResult   run_records(ledger) + plan_adaptive: the old cost
//                          per finished job (it grows with the results)
//   BM_ReadNewResultsOnly  results_after (nothing new) + plan_adaptive: the
//                          new cost per finished job
//   BM_PlanOnly            plan_adaptive alone over the kept records
//
// Run: build/bench/coord_adaptive_plan_bench --campaign campaigns/fidelity-adaptive.toml
//        --ledger runs/fidelity-readings/ledger.sqlite [benchmark flags]
// The ledger must hold trainer results of the campaign's grid points (the
// campaign whose ledger it is, or an adaptive campaign over the same grid).
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstring>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "coordinator/adaptive/plan.h"
#include "coordinator/analysis/ledger_records.h"
#include "coordinator/campaign/campaign.h"
#include "coordinator/campaign/jobs.h"
#include "coordinator/ledger/ledger.h"

namespace {

using namespace tom::coord;

struct Setup {
  Campaign campaign;
  std::vector<Job> jobs;
  std::unique_ptr<Ledger> ledger;
  std::map<std::string, RunRecord> results;
};

Setup* g_setup = nullptr;

void BM_RereadEveryResult(benchmark::State& state) {
  for (auto _ : state) {
    std::map<std::string, RunRecord> results;
    for (RunRecord& r : run_records(*g_setup->ledger)) results[r.job_id] = std::move(r);
    benchmark::DoNotOptimize(plan_adaptive(g_setup->campaign, g_setup->jobs, results));
  }
  state.counters["results"] = static_cast<double>(g_setup->results.size());
}

void BM_ReadNewResultsOnly(benchmark::State& state) {
  std::map<std::string, RunRecord> results = g_setup->results;
  int64_t cursor = 0;
  for (const ResultRecord& r : g_setup->ledger->results_after(JobKind::kTrain, &cursor))
    results[r.job] = run_record(*g_setup->ledger, r);
  for (auto _ : state) {
    for (const ResultRecord& r : g_setup->ledger->results_after(JobKind::kTrain, &cursor))
      results[r.job] = run_record(*g_setup->ledger, r);
    benchmark::DoNotOptimize(plan_adaptive(g_setup->campaign, g_setup->jobs, results));
  }
  state.counters["results"] = static_cast<double>(results.size());
}

void BM_PlanOnly(benchmark::State& state) {
  for (auto _ : state)
    benchmark::DoNotOptimize(plan_adaptive(g_setup->campaign, g_setup->jobs, g_setup->results));
}

BENCHMARK(BM_RereadEveryResult)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ReadNewResultsOnly)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PlanOnly)->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  std::string campaign_path, ledger_path;
  std::vector<char*> rest = {argv[0]};
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--campaign") && i + 1 < argc)
      campaign_path = argv[++i];
    else if (!std::strcmp(argv[i], "--ledger") && i + 1 < argc)
      ledger_path = argv[++i];
    else
      rest.push_back(argv[i]);
  }
  if (campaign_path.empty() || ledger_path.empty()) {
    std::fprintf(stderr, "usage: %s --campaign FILE --ledger LEDGER [benchmark flags]\n", argv[0]);
    return 2;
  }
  try {
    static Setup s;
    s.campaign = load_campaign(campaign_path);
    s.jobs = expand_jobs(s.campaign);
    s.ledger = Ledger::open_existing(ledger_path);
    for (RunRecord& r : run_records(*s.ledger)) s.results[r.job_id] = std::move(r);
    g_setup = &s;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 2;
  }
  int n = static_cast<int>(rest.size());
  benchmark::Initialize(&n, rest.data());
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
