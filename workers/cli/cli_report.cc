// `tomsweep report`: tables, plots and index.html from a campaign's ledger or results.csv.
#include <iostream>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "coordinator/adaptive/plan.h"
#include "coordinator/analysis/ledger_records.h"
#include "coordinator/analysis/report.h"
#include "coordinator/analysis/results.h"
#include "coordinator/campaign/campaign.h"
#include "coordinator/ledger/ledger.h"
#include "sim/base/error.h"
#include "workers/cli/cli.h"

namespace tom::workers {

namespace {

struct ReportArgs {
  std::string csv;
  std::string db;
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
  CLI::Option* csv = cmd->add_option("--csv", args->csv, "results.csv: one row per training run");
  CLI::Option* db = cmd->add_option("--db", args->db, "A campaign's ledger (SQLite)");
  csv->excludes(db);
  db->excludes(csv);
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
  cmd->callback([args, cmd] {
    if (args->csv.empty() == args->db.empty())
      throw InputError("report: give exactly one of --db FILE or --csv FILE");
    coord::ReportOptions options;
    std::vector<coord::RunRecord> records;
    std::vector<coord::BoundRecord> bounds;
    if (!args->db.empty()) {
      auto ledger = coord::Ledger::open_existing(args->db);
      records = coord::run_records(*ledger);
      bounds = coord::bound_records(*ledger);
      // The campaign's [analysis] settings, unless given on the command line.
      const coord::Campaign c = coord::campaign_from_spec(ledger->spec());
      if (cmd->count("--paired") == 0) args->paired = c.paired;
      if (cmd->count("--alpha") == 0) args->alpha = c.alpha;
      if (cmd->count("--title") == 0) args->title = "tomsweep report: " + c.name;
    } else {
      records = coord::read_results_csv(args->csv);
    }
    options.tables.paired = args->paired;
    options.tables.alpha = args->alpha;
    // A misspelt param would leave the tables split, silently. (With no run
    // yet, e.g. a campaign early on, there is nothing to check against.)
    std::set<std::string> known;
    for (const auto& r : records)
      for (const auto& [k, v] : r.params) known.insert(k);
    for (const std::string& p : args->ignore) {
      if (p == "arch" || p == "maps")
        throw InputError("report --ignore-param '" + p +
                         "': the tables are always split by arch and maps");
      if (records.empty() || known.count(p)) continue;
      std::string list;
      for (const auto& k : known)
        if (k != "arch" && k != "maps") list += (list.empty() ? "" : ", ") + k;
      throw InputError("report --ignore-param '" + p + "': no run has that param (" +
                       (list.empty() ? std::string("the runs have none") : "params: " + list) +
                       ")");
    }
    options.tables.ignore_params.insert(args->ignore.begin(), args->ignore.end());
    options.curve_jobs = args->curves;
    options.title = args->title;
    if (!args->db.empty()) coord::adapt_report(*coord::Ledger::open_existing(args->db), records, options);
    coord::run_report(records, bounds, args->out, options, std::cout);
  });
}

}  // namespace tom::workers
