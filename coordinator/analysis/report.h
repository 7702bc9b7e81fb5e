// The campaign report: tables (Markdown, CSV, LaTeX), results.csv, SVG plots and a
// self-contained index.html (inline CSS and SVG, no scripts, no network), written
// into one folder. Not thread-safe for the same out_dir; otherwise pure.
#pragma once

#include <iosfwd>
#include <string>
#include <utility>
#include <vector>

#include "coordinator/analysis/bounds.h"
#include "coordinator/analysis/results.h"
#include "coordinator/analysis/tables.h"

namespace tom::coord {

struct ReportOptions {
  TableOptions tables;
  // Job ids whose learning curves are plotted. Empty: in the first table set, at its
  // largest map count, the best-validation run of each arch at that arch's best rate.
  std::vector<std::string> curve_jobs;
  std::string title = "tomsweep report";
  // Appended to tables.md (e.g. an adaptive campaign's decisions), and further
  // files (name, content) written beside the others.
  std::string extra_markdown;
  std::vector<std::pair<std::string, std::string>> extra_files;
};

struct ReportResult {
  std::vector<std::string> files;  // every file written, relative to out_dir, in order
  std::string markdown;            // the content of tables.md
};

// Writes into out_dir (created if missing; files there of the same names are replaced):
// results.csv, tables.md, tables.csv, tables.tex, accuracy_<cond>[-N].svg,
// gain_<family>[-N].svg, learning_curves.svg, index.html ([-N]: table set N when the
// campaign has more than one). Throws tom::InputError for no records, an unknown
// curve job id or an out_dir that cannot be created (e.g. it is a file),
// std::runtime_error if a file cannot be written.
ReportResult write_report(const std::vector<RunRecord>& records, const ReportOptions& options,
                          const std::string& out_dir);
// The same with the campaign's bound results (coordinator/analysis/bounds.h): the world sweep
// table is added to tables.md and index.html, and world.csv is written. `records` may
// be empty when `bounds` is not (a world sweep: then only tables.md, world.csv and
// index.html). Throws InputError if both are empty.
ReportResult write_report(const std::vector<RunRecord>& records,
                          const std::vector<BoundRecord>& bounds, const ReportOptions& options,
                          const std::string& out_dir);

// The CLI's report step: write_report, then print the Markdown tables and the path of
// index.html to `out`. Returns 0 (the exit code); errors are thrown as write_report does.
int run_report(const std::vector<RunRecord>& records, const std::string& out_dir,
               const ReportOptions& options, std::ostream& out);
int run_report(const std::vector<RunRecord>& records, const std::string& out_dir,
               const ReportOptions& options = {});  // prints to std::cout
int run_report(const std::vector<RunRecord>& records, const std::vector<BoundRecord>& bounds,
               const std::string& out_dir, const ReportOptions& options, std::ostream& out);

}  // namespace tom::coord
