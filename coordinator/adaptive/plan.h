// The adaptive plan of a campaign (docs/campaigns.md, "Adaptive campaigns"):
// which trainer jobs it needs, given the results it has. Learning-rate
// halving per (map count, extra axes, arch) on mean validation accuracy, then
// sequential seeds per (map count, extra axes), each BEL - NoBEL cell tested
// at every look with a group-sequential rule. The plan is a pure function of
// the campaign and the results of the jobs it asked for, read in a fixed
// order, so a restarted coordinator, `tomsweep run` on a copy of the ledger
// and `tomsweep replay` on a full ledger all make the same decisions.
#pragma once

#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "coordinator/adaptive/sequential.h"
#include "coordinator/analysis/report.h"
#include "coordinator/analysis/results.h"
#include "coordinator/analysis/tables.h"
#include "coordinator/campaign/campaign.h"
#include "coordinator/campaign/jobs.h"
#include "coordinator/ledger/ledger.h"

namespace tom::coord {

// One rate at one rung: its runs so far and their mean validation accuracy
// (a diverged run counts as 0).
struct RateScore {
  double lr = 0;
  int runs = 0;
  double mean_val = 0;
  bool kept = false;  // goes on to the next rung (or is the chosen rate)
};

struct Rung {
  int seeds = 0;                 // seeds per rate at this rung
  std::vector<RateScore> rates;  // the rates still in, lr ascending
  bool decided = false;          // every run of the rung is in
};

// Halving of one (map count, extra axes, arch).
struct HalvingGroup {
  int maps = 0;
  std::string axes;  // "min_history=2" ("" without extra axes)
  std::string arch;
  std::vector<Rung> rungs;
  std::optional<double> chosen;  // the last rate left
};

// One BEL - NoBEL cell of the tables and what the sequential rule made of it.
struct CellDecision {
  int maps = 0;
  std::string axes;
  std::string table;                 // table id: global, hidden, neglected, ...
  std::vector<std::string> keys;     // the row's keys after the map count ("1", "seen"; ...)
  std::string condition;             // its metric key
  int look = 0;                      // 1-based look of the decision; 0: still open
  int seeds = 0;                     // seeds per arm behind the decision (or so far)
  std::optional<double> diff;        // bel - nobel, percent points
  double z = 0;                      // |z| from the test's two-sided p
  double boundary = 0;               // the look's two-sided z boundary
  std::optional<double> p;           // the test's nominal p
  std::optional<double> p_adjusted;  // stage-wise adjusted p (decided cells)
  double power = 0;                  // conditional power at the decision
  // "significant", "futile" (stopped early, conditional power below the
  // threshold), "not significant" (last look, boundary not crossed), "open".
  std::string decision = "open";
};

// The looks of one (map count, extra axes).
struct LookGroup {
  int maps = 0;
  std::string axes;
  int looks_done = 0;    // looks whose every run is in and tested
  int seeds = 0;         // seeds per arm asked for so far
  bool stopped = false;  // every cell decided, or the last look done
  std::vector<CellDecision> cells;
};

struct AdaptivePlan {
  std::vector<std::string> wanted;    // job ids needed so far, in expansion order
  std::set<std::string> missing;      // wanted trainer jobs without a result yet
  bool complete = false;              // nothing more will ever be added
  std::vector<HalvingGroup> halving;  // campaigns with lr = "halving"
  std::vector<LookGroup> looks;       // every (map count, axes); cells only if sequential
  Boundaries bounds;                  // the sequential design (empty if none)
  std::set<std::string> table_jobs;   // wanted trainer jobs the tables use (chosen rates)
  int trainer_jobs = 0;               // trainer jobs of the full grid
  int trainer_wanted = 0;             // of them, wanted so far
  // One line per group: "maps=25 bel: rung 2/3 (3 rates x 6 seeds)", "maps=25:
  // look 1/3 done, 30 of 52 cells decided".
  std::vector<std::string> status_lines() const;
};

// The plan of `c` (c.adaptive.present, or a fixed plan that wants every job)
// from `jobs` (expand_jobs(c)) and the results at hand, by job id (results of
// jobs the plan does not ask for are never read). Throws InputError if a
// result's grid point does not match its job. Pure; thread-safe.
AdaptivePlan plan_adaptive(const Campaign& c, const std::vector<Job>& jobs,
                           const std::map<std::string, RunRecord>& results);

// plan_adaptive on the campaign of `ledger` (its spec) and its committed
// trainer results. Thread-safe as Ledger is.
AdaptivePlan plan_from_ledger(const Ledger& ledger);

// A few lines that say the rule of c.adaptive ("lr halving from 3 seeds per
// rate, doubling per rung; ..."), for `jobs` and the report. Pure.
std::vector<std::string> describe_adaptive(const Campaign& c);

// The records the tables of an adaptive campaign use: those of table_jobs (the
// wanted jobs, and under halving only those at each group's chosen rate). Pure.
std::vector<RunRecord> plan_records(const AdaptivePlan& plan,
                                    const std::map<std::string, RunRecord>& results);

// For the report of an adaptive campaign's ledger: replaces `records` by
// plan_records and adds the plan's Markdown (to tables.md) and adaptive.csv to
// `options`. Leaves both alone for another campaign. Thread-safe as Ledger is.
void adapt_report(const Ledger& ledger, std::vector<RunRecord>& records, ReportOptions& options);

// `v` with `digits` decimals ("0.043"), as every adaptive table prints. Pure.
std::string format_fixed(double v, int digits);

// The decisions as Markdown (rungs, then every cell) and as CSV (one row per
// cell: maps, axes, table, keys, condition, look, seeds, diff, z, boundary, p,
// p_adjusted, power, decision). Pure.
std::string render_adaptive_markdown(const AdaptivePlan& plan);
std::string render_adaptive_csv(const AdaptivePlan& plan);

}  // namespace tom::coord
