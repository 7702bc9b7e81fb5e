// `tomsweep report`: tables, plots and index.html from a campaign's results.csv.
#include <memory>
#include <string>
#include <vector>

#include "coordinator/report.h"
#include "coordinator/results.h"
#include "sim/error.h"
#include "workers/cli.h"

namespace tom::workers {

namespace {

struct ReportArgs {
  std::string csv;
  std::string out;
  bool paired = false;
  double alpha = 0.05;
  std::vector<std::string> curves;
  std::vector<std::string> ignore;
  std::string title = "tomsweep report";
};

}  // namespace

void add_report_commands(CLI::App& app) {
  auto args = std::make_shared<ReportArgs>();
  CLI::App* cmd = app.add_subcommand(
      "report", "Write the five tables (Markdown, CSV, LaTeX), SVG plots and index.html");
  cmd->add_option("--csv", args->csv, "results.csv: one row per training run")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--out", args->out, "Output folder (created if missing)")->required();
  cmd->add_flag("--paired", args->paired, "Paired t-test by seed instead of Welch's t-test");
  cmd->add_option("--alpha", args->alpha, "Significance level for the marks")
      ->check(CLI::Range(1e-9, 0.5));
  cmd->add_option("--curve", args->curves,
                  "Job id whose learning curve to plot (repeatable; default: best run of "
                  "each arch at the largest map count)");
  cmd->add_option("--ignore-param", args->ignore,
                  "Param that must not split the tables into sets (repeatable)");
  cmd->add_option("--title", args->title, "Report title");
  cmd->callback([args] {
    const std::vector<coord::RunRecord> records = coord::read_results_csv(args->csv);
    coord::ReportOptions options;
    options.tables.paired = args->paired;
    options.tables.alpha = args->alpha;
    options.tables.ignore_params.insert(args->ignore.begin(), args->ignore.end());
    options.curve_jobs = args->curves;
    options.title = args->title;
    coord::run_report(records, args->out, options);
  });
}

}  // namespace tom::workers
