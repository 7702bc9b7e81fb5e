// Bound jobs' results (docs/campaigns.md "World sweeps"): the payload a worker sends
// for a bound job, its validation, one BoundRecord per placement seed, and the world
// sweep table (world point -> ideal-observer bound per condition and phase, mean and
// spread over the test map sets). Every function is pure and thread-safe.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace tom::coord {

// The payload of a bound job from the sps::observer_bound JSON of each placement seed:
// {"bounds": [<one per seed>]}. A condition or phase without samples has no mean, so
// its "bound" and "bound_history" are dropped and "empty": true says so (JSON null
// never stands for a number). Throws std::invalid_argument if an entry is not the
// observer_bound shape.
nlohmann::json bound_payload(const std::vector<nlohmann::json>& per_seed);

// Checks a bound job's payload as bound_payload writes it: "bounds" a non-empty array
// of objects with an integer "seed" and "window", "conditions" an object of entries
// {"samples" >= 0, "skipped" >= 0, "bound" and "bound_history" shares in [0, 1] when
// samples > 0, else "empty": true and neither, "phases" (optional) the same per
// phase}; no null anywhere. Throws tom::InputError naming the JSON path.
void check_bound_payload(const nlohmann::json& payload);

// One placement seed of one bound job.
struct BoundRecord {
  std::string job_id;
  nlohmann::json point = nlohmann::json::object();  // world point: setting -> value
  int map_set = 0;
  int window = 5;
  bool include_final = true;
  std::string distractors = "any-free";
  int min_history = 0;
  uint64_t seed = 1;
  // Metric key (a condition, or "<condition>@<phase>") -> share / samples. Keys
  // without samples are absent from bound and bound_history.
  std::map<std::string, double> bound, bound_history;
  // The phase-agnostic window observer and the ceiling (sps/api.h), when the
  // build reports them.
  std::map<std::string, double> bound_agnostic, ceiling;
  std::map<std::string, long> samples;
  double mean_steps = 0;  // of the base pool's trajectories, when the build reports it
};

// The records of one committed bound job (descriptor as coord::expand_jobs writes
// it, payload checked by check_bound_payload). Throws InputError naming the job.
std::vector<BoundRecord> bound_records_from(const std::string& job_id,
                                            const nlohmann::json& descriptor,
                                            const nlohmann::json& payload);

// Mean and sample standard deviation over map sets, in percent.
struct Spread {
  int n = 0;                 // map sets
  double mean = 0;           // meaningful if n > 0
  std::optional<double> sd;  // n >= 2
};

// One row of the world table: one world point at one set of bound settings.
struct WorldRow {
  std::string label;  // "defaults", or "min_free_fraction=0.7, window=3"
  nlohmann::json point = nlohmann::json::object();
  int window = 5;
  bool include_final = true;
  std::string distractors;
  int min_history = 0;
  int map_sets = 0;
  double samples = 0;                           // global samples per map set, mean
  std::map<std::string, double> phase_samples;  // phase -> global samples per map set, mean
  double mean_steps = 0;  // mean steps per trajectory of the base pool (0: not reported)
  // key -> spread over map sets (placement seeds averaged within a map set first)
  std::map<std::string, Spread> bound, bound_history, bound_agnostic, ceiling;
};

// Rows in the order their points first appear in `records` (job order: the defaults
// first in a one-at-a-time sweep). Empty for no records.
std::vector<WorldRow> build_world_table(const std::vector<BoundRecord>& records);

// "53.10 ± 1.20" ("53.10" for one map set, "n/a" without data).
std::string format_spread(const Spread& s);

// Renderers: Markdown (the bound of the window and of the history observer for the
// main keys), long-form CSV (every key, both observers: label, point, window,
// include_final, distractors, min_history, condition, phase, observer, mean, sd,
// map_sets, samples) and an HTML fragment with the Markdown's table.
std::string render_world_markdown(const std::vector<WorldRow>& rows);
std::string render_world_csv(const std::vector<WorldRow>& rows);
std::string render_world_html(const std::vector<WorldRow>& rows);

}  // namespace tom::coord
