// Monte Carlo checks of the adaptive rules without training (docs/campaigns.md,
// "Adaptive campaigns"): campaigns drawn from normal distributions with the
// spreads a ledger measured, played through the same rules as plan.h, against
// the fixed design that runs every seed. Every function is pure and
// thread-safe; the draws come from the seeded sim::Rng only.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "coordinator/analysis/tables.h"
#include "coordinator/campaign/campaign.h"

namespace tom::coord {

// One BEL - NoBEL cell and the spread of its per-seed paired difference (points).
struct CellSpread {
  std::string name;  // "global 25", "neglected 25 1 seen", ...
  int maps = 0;
  double sd = 0;
};

// The cells of `sets` with a paired test and a spread: sd = |diff| sqrt(n) / |t|
// (the paired t statistic read backwards), cells with t = 0 or undefined left
// out. Pure.
std::vector<CellSpread> measured_spreads(const std::vector<TableSet>& sets);

struct SequentialSim {
  double effect = 0;  // the true BEL - NoBEL difference of every cell (points)
  int campaigns = 0;  // replicates of one (map count) group of cells
  int cells = 0;
  double reject_sequential = 0;    // share of cells the sequential rule calls significant
  double reject_fixed = 0;         // the same for the paired t-test on every seed
  double disagree = 0;             // share of cells where the two conclusions differ
  double mean_seeds = 0;           // seeds per arm at which the group stopped
  std::vector<double> stopped_at;  // share of groups stopped at each look
};

// Plays `campaigns` groups, each cell's paired differences drawn N(effect,
// sd) for the grid's seeds, through c.adaptive's looks, spending and futility
// (paired t-test -> two-sided p -> |z|, as the plan does). Throws InputError
// if c has no sequential seeds or `cells` is empty.
SequentialSim simulate_sequential(const Campaign& c, const std::vector<CellSpread>& cells,
                                  double effect, int campaigns, uint64_t seed);

struct HalvingSim {
  int campaigns = 0;
  double keep_best = 0;         // share in which halving keeps the truly best rate
  double keep_best_fixed = 0;   // the same for the best mean over every seed of every rate
  double mean_runs = 0;         // runs halving spends per (map count, arch)
  double mean_final_seeds = 0;  // seeds the chosen rate had when chosen
};

// Halving of c.lr under c.adaptive.rung_seeds, the runs of rate i drawn
// N(true_means[i], sd) (validation accuracy), the same draw of a (rate, seed)
// at every rung, as a run is. Throws InputError if c has no halving or the
// means do not match c.lr.
HalvingSim simulate_halving(const Campaign& c, const std::vector<double>& true_means, double sd,
                            int campaigns, uint64_t seed);

}  // namespace tom::coord
