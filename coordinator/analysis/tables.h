// The paper's five tables (SPEC §6) as data, and their renderers (Markdown, CSV,
// LaTeX booktabs, HTML). Choices (docs/analysis.md):
//  - Records are split into table sets by every param other than arch, lr, maps and
//    seed that takes more than one value (e.g. min_history); one set per combination.
//  - In each set, the best learning rate of each (map count, arch) is the one with the
//    highest mean validation accuracy over its seeds (ties: the smaller rate). Every
//    cell of every table at that map count uses the runs at that rate.
//  - Accuracies are shown in percent, variances in %², diff = bel − nobel, p two-sided
//    (Welch, or paired by seed); "significant" means p < alpha (0.05).
// Every function is pure and thread-safe; results own their data.
#pragma once

#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "coordinator/analysis/results.h"
#include "coordinator/analysis/stats.h"

namespace tom::coord {

struct TableOptions {
  bool paired = false;  // paired t-test by seed instead of Welch
  double alpha = 0.05;  // significance level for the marks
  // Params that never split table sets: by default the trainer descriptor's job kind and
  // its training dataset id (coordinator/campaign/jobs.h), which follow from the grid axes.
  std::set<std::string> ignore_params = {"kind", "train_dataset"};
};

// The learning rate chosen for one (map count, arch) of a table set.
struct BestLr {
  int maps = 0;
  std::string arch;
  double lr = 0;
  double mean_val_accuracy = 0;  // share, 0..1
  int seeds = 0;                 // runs averaged at that rate
  // Every rate tried: (lr, mean validation accuracy, runs), by lr ascending.
  struct Candidate {
    double lr;
    double mean_val_accuracy;
    int runs;
  };
  std::vector<Candidate> candidates;
};

// bel against nobel for one condition at one map count (one table row).
struct Cell {
  std::string condition;
  int maps = 0;
  std::optional<double> bel_lr, nobel_lr;         // unset if the arch has no runs at this count
  Summary bel, nobel;                             // accuracy in %, variance in %²; n = 0: no data
  std::optional<double> diff;                     // bel.mean − nobel.mean, when both have data
  TestResult test;                                // Welch or paired, as the options say
  bool paired = false;                            // which test `test` is
  bool significant = false;                       // test.p < alpha
  std::vector<std::string> bel_jobs, nobel_jobs;  // the job ids behind the numbers
  // The ideal-observer bound of the same samples (%, SPEC §4): the mean over the runs
  // behind the numbers (both archs; each run's seed fixes its placement). `bound` is
  // the reachable one (ceiling: whole history, not told the phase), `bound_history` the
  // whole-history observer told the phase (out of reach). Unset when no run
  // reports it (metrics of a build without bounds).
  std::optional<double> bound, bound_history;
  int bel_diverged = 0, nobel_diverged = 0;  // runs at that lr whose training diverged
};

// Tables 1-5 are the paper's; the others are ours: the global condition by phase,
// the hidden condition read over the whole history, and the viewed-K distractors (the
// first release's reading of "neglected").
enum class TableKind {
  kGlobal = 1,
  kHidden = 2,
  kNeglected = 3,
  kAligned = 4,
  kAgents = 5,
  kPhases = 6,
  kHiddenHistory = 7,
  kViewed = 8
};

struct TableRow {
  std::vector<std::string> keys;  // one per Table::key_names ("25"; "25","1","seen"; ...)
  Cell cell;
};

struct Table {
  TableKind kind = TableKind::kGlobal;
  std::string id;     // "global", "phases", "hidden", "hidden-history", "neglected",
                      // "viewed", "aligned", "agents"
  std::string title;  // "Table 1. Global target accuracy (%)"
  std::vector<std::string> key_names;
  bool show_lr = false;  // the global table reports the chosen learning rates
  std::vector<TableRow> rows;
};

// One combination of the extra grid axes and its tables.
struct TableSet {
  std::map<std::string, std::string> axes;  // the varying extra axes and their values
  std::string label;                        // "min_history=2" ("" if nothing varies)
  std::vector<RunRecord> runs;              // the records of this set (none diverged)
  std::vector<RunRecord> diverged;          // its runs whose training diverged
  std::vector<BestLr> best_lr;              // by (maps, arch)
  std::vector<Table> tables;                // in paper order, present ones only
  std::vector<std::string> omitted;         // one line per table left out, saying why
};

// Splits, chooses learning rates and builds every table. Sets are ordered by their
// axis values (numbers numerically). Throws tom::InputError for no records.
std::vector<TableSet> build_tables(const std::vector<RunRecord>& records,
                                   const TableOptions& opt = {});

// The map counts of a set, ascending.
std::vector<int> map_counts(const TableSet& set);

// The chosen rate of (maps, arch) in `set`, or nullptr if that arch has no runs there.
// The pointer is into `set`.
const BestLr* find_best_lr(const TableSet& set, int maps, const std::string& arch);

// One cell: metric key `condition` (a condition, or "<condition>@<phase>") at `maps`
// train maps, runs at the best rates.
Cell compare_condition(const TableSet& set, int maps, const std::string& condition,
                       const TableOptions& opt = {});

// Text forms of the numbers, shared by every renderer: "n/a" when undefined.
std::string format_percent(const std::optional<double>& v);  // "43.21"
std::string format_diff(const std::optional<double>& v);     // "+2.31"
std::string format_p(const TestResult& t);                   // "0.012", "<0.001", "n/a"

// Renderers. Markdown: one section per set, each table, footnotes, omitted lines.
// CSV: one long-form row per table row, full precision. LaTeX: one booktabs table
// environment per table (needs \usepackage{booktabs}). HTML: a fragment of <table>s.
std::string render_markdown(const std::vector<TableSet>& sets, const TableOptions& opt = {});
std::string render_tables_csv(const std::vector<TableSet>& sets);
std::string render_latex(const std::vector<TableSet>& sets, const TableOptions& opt = {});
// Escapes &, <, > and " for HTML and SVG (XML) text and attributes. Pure.
std::string html_escape(const std::string& s);

std::string render_html_tables(const std::vector<TableSet>& sets, const TableOptions& opt = {});

}  // namespace tom::coord
