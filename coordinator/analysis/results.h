// Training-run results: one RunRecord per finished trainer job, built from the
// trainer's JSON (record_from_json) or read back from results.csv. This is the
// only input of the statistics, the tables, the plots and the report.
#pragma once

#include <iosfwd>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

namespace tom::coord {

// One trained network (one seed at one grid point) and its test metrics.
// Accuracies are shares in [0, 1]; the tables convert them to percent.
struct RunRecord {
  std::string job_id;
  // Every grid axis value as text ("maps" -> "25", "lr" -> "0.0005", "arch" -> "bel",
  // "min_history" -> "2", ...). Holds arch, lr and maps too; never seed.
  std::map<std::string, std::string> params;
  std::string arch;  // "bel" | "nobel"
  double lr = 0;
  int maps = 0;
  int seed = 0;
  int epochs_run = 0;
  double val_accuracy = 0;  // best validation target accuracy (picks the learning rate)
  // Metric key -> target accuracy. A key is a condition name (SPEC §4: global, hidden,
  // hidden-history, neglected-K-seen|unseen, viewed-K-*, aligned-K-*, agent-S) or
  // "<condition>@<phase>" (phase: unseen, sighting, later, final) for that condition's
  // samples in one phase. A key without samples is absent.
  std::map<std::string, double> accuracy;
  std::map<std::string, long> samples;  // key -> evaluated samples
  // Key -> the ideal-observer bound (SPEC §4, a share) of the same samples: `bound` the
  // window observer, `bound_history` the whole-history one. Empty for metrics written
  // by builds without bounds.
  std::map<std::string, double> bound, bound_history;
  // Key -> the reachable bound (`ceiling`: whole history, not told the phase;
  // docs/fidelity.md): what the tables' Bound column shows. Empty for metrics
  // written before it.
  std::map<std::string, double> ceiling;
  std::vector<double> val_curve;  // validation target accuracy per epoch, in order
  // Other test metrics by name: next_action_accuracy, next_position_accuracy, belief_kl.
  std::map<std::string, double> extras;
  // "epoch E, LOSS loss" when training diverged (a non-finite loss; no model, no
  // metrics): the run counts in the seeds column and in no mean. Empty otherwise.
  std::string diverged;
  // Every setting the trainer ran under (its run JSON's "settings", seed and
  // threads left out) as canonical JSON, so a default that changed between
  // builds shows; empty for results of builds that did not send them and for
  // records read back from results.csv.
  std::string settings;
};

// The extra metric names record_from_json keeps, in column order.
const std::vector<std::string>& extra_metric_names();

// Sort key of a metric key: global, hidden, hidden-history, neglected-1-seen,
// neglected-1-unseen, ... neglected-3-unseen, viewed-K-*, aligned-K-*, agent-S by S
// descending, then any other name alphabetically; "<condition>@<phase>" right after its
// condition, phases in the order unseen, sighting, later, final. Returns true when a
// sorts before b. Pure; thread-safe.
bool condition_less(const std::string& a, const std::string& b);

// The phases of SPEC §4 in their order: unseen, sighting, later, final.
const std::vector<std::string>& phase_names();
// "<condition>@<phase>"; and the split of a key into its two parts (phase empty for a
// plain condition). Pure.
std::string phase_key(const std::string& condition, const std::string& phase);
std::pair<std::string, std::string> split_key(const std::string& key);

// Builds a record from the trainer's three JSON documents (schemas in docs/analysis.md):
// the job descriptor (arch, lr, maps, seed and every other scalar grid axis), the
// train_run summary (epochs_run, best_val_target_accuracy, history[]) and the test
// metrics (conditions{name: {target_accuracy, samples, bound, bound_history,
// phases{phase: {target_accuracy, samples, bound, bound_history}}}}, next_*_accuracy,
// belief_kl). bound, bound_history and phases are optional (older builds wrote none);
// a null mean with zero samples is read as "no value".
// Throws tom::InputError naming the job and the JSON path of the first bad field.
RunRecord record_from_json(const std::string& job_id, const nlohmann::json& descriptor,
                           const nlohmann::json& train_run, const nlohmann::json& metrics);

// One line per grid point (the runs with equal params) whose runs ran under
// different settings, naming each setting that differs with its values and
// run counts, e.g. "maps=25 arch=bel lr=0.001: patience 15 (3 runs), 8 (9
// runs)". Runs with no settings recorded are not compared. Empty when every
// grid point's runs agree. Pure; thread-safe.
std::vector<std::string> mixed_settings(const std::vector<RunRecord>& records);

// Writes one CSV row per record (RFC 4180 quoting, '\n' line ends). Columns, in this
// stable order: job_id, arch, maps, lr (from the typed fields), every other param name
// (sorted), seed, epochs_run, val_accuracy,
// accuracy:<key>, samples:<key>, bound:<key> and bound_history:<key> for every metric
// key (condition_less order: each condition, then its phases as <cond>@<phase>),
// the extra metrics, val_curve (values joined by ';'). Missing values are empty cells.
// Doubles are written in shortest round-trip form, so reading gives the same bits.
// Throws std::invalid_argument if a param name collides with a fixed column.
void write_results_csv(const std::vector<RunRecord>& records, std::ostream& out);
// As above, into a file (replaced). Throws tom::IoError if it cannot be written.
void write_results_csv(const std::vector<RunRecord>& records, const std::string& path);

// Reads what write_results_csv wrote (columns in any order; unknown columns are params).
// `name` is used in messages. Throws tom::InputError "name:line: what" on a
// malformed row, a missing required column (job_id, arch, lr, maps, seed), a bad number,
// or a file without rows.
std::vector<RunRecord> read_results_csv(std::istream& in, const std::string& name);
std::vector<RunRecord> read_results_csv(const std::string& path);

// Writes `fields` as one CSV row: RFC 4180 quoting (a field holding a comma,
// quote or line break is quoted, quotes doubled), then '\n'.
void write_csv_row(std::ostream& out, const std::vector<std::string>& fields);

// Shortest text that reads back as the same double, as a plain decimal unless the
// exponent form is more than 4 characters shorter ("0.00015", "25", "1e-20").
std::string format_double(double v);

}  // namespace tom::coord
