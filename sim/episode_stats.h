// Summary statistics of a dataset's episodes, as printed by `tomsweep inspect`
// (the statistics of result tables are coordinator/analysis/stats.h).
#pragma once

#include <string>
#include <vector>

#include "sim/dataset.h"

namespace tom::sim {

struct EpisodeStats {
  int simulations = 0;  // 0 = all trajectories
  int trajectories = 0;
  double reach_rate = 0.0;    // share that stood on the target within the cap
  double mean_steps = 0.0;    // failures counted at the cap
  double median_steps = 0.0;  // failures counted at the cap
  int out_of_view = 0;        // trajectories whose target starts out of view
  double mean_steps_out_of_view = 0.0;
  double entropy_start = 0.0;       // mean belief entropy (bits) at t = 0; NaN without beliefs
  double entropy_first_seen = 0.0;  // mean entropy just before the target is first seen
  int samples = 0;                  // sum of steps (one SPS sample per step)
};

// Returns the statistics of all trajectories first, then one row per
// simulation count when the dataset holds more than one.
std::vector<EpisodeStats> episode_stats(const Dataset& d);

}  // namespace tom::sim
