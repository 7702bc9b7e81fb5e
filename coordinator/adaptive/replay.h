// `tomsweep replay`: an adaptive campaign played against results that already
// hold every run of its full grid (one or more ledgers), and its conclusions
// set beside those of the full grid. Pure; thread-safe.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "coordinator/adaptive/plan.h"

namespace tom::coord {

struct ReplayRow {
  CellDecision adaptive;            // the rule's decision (or, without sequential seeds,
                                    // the fixed test on the runs it kept)
  std::optional<double> full_diff;  // the full grid's BEL - NoBEL and its p
  std::optional<double> full_p;
  bool full_significant = false;
  bool agree = false;  // same side of alpha, and the same sign when significant
};

struct Replay {
  AdaptivePlan plan;
  std::vector<ReplayRow> rows;
  int agree = 0;
  int runs_used = 0;  // trainer runs the rule asked for
  int runs_full = 0;  // trainer runs of the full grid
  // Per (maps, arch): the rate halving chose and the one the full grid's
  // tables choose ("maps=25 bel: halving 0.001, full grid 0.001").
  std::vector<std::string> rates;
};

// Plays c (which must have an [adaptive] table) on `results` (every trainer
// job of expand_jobs(c) by id). Throws InputError naming the first few runs
// the rule or the full grid needs that `results` lack.
Replay replay_adaptive(const Campaign& c, const std::map<std::string, RunRecord>& results);

// The comparison as Markdown: runs used, rates, one row per cell; and the
// job ids the rule used with their grid points, one per line.
std::string render_replay_markdown(const Replay& r);
std::string render_replay_runs(const Replay& r, const std::vector<Job>& jobs);

}  // namespace tom::coord
