// tomsweep replay / simulate: adaptive campaigns checked without training
// (docs/campaigns.md, "Adaptive campaigns").
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "coordinator/adaptive/replay.h"
#include "coordinator/adaptive/simulate.h"
#include "coordinator/analysis/ledger_records.h"
#include "coordinator/analysis/report.h"
#include "coordinator/campaign/campaign.h"
#include "coordinator/ledger/ledger.h"
#include "sim/base/error.h"
#include "sim/base/files.h"
#include "workers/cli/cli.h"

namespace tom::workers {
namespace {

// Trainer results of every ledger by job id; the first ledger holding a job wins.
std::map<std::string, coord::RunRecord> read_ledgers(const std::vector<std::string>& paths) {
  std::map<std::string, coord::RunRecord> out;
  for (const std::string& p : paths) {
    const auto l = coord::Ledger::open_existing(p);
    for (coord::RunRecord& r : coord::run_records(*l)) out.emplace(r.job_id, std::move(r));
  }
  return out;
}

struct ReplayArgs {
  std::string campaign;
  std::vector<std::string> ledgers;
  std::string out;
};

void replay(const ReplayArgs& a) {
  const coord::Campaign c = coord::load_campaign(a.campaign);
  if (!c.adaptive.present)
    throw InputError(a.campaign + ": no [adaptive] table: nothing to replay");
  const auto results = read_ledgers(a.ledgers);
  const coord::Replay r = coord::replay_adaptive(c, results);
  const std::string md = coord::render_replay_markdown(r);
  std::printf("%s", md.c_str());
  if (a.out.empty()) return;
  coord::ReportOptions ro;
  ro.title = "tomsweep replay: " + c.name;
  ro.tables.paired = c.paired;
  ro.tables.alpha = c.alpha;
  ro.extra_markdown = "\n" + coord::render_adaptive_markdown(r.plan) + "\n" + md;
  ro.extra_files = {{"adaptive.csv", coord::render_adaptive_csv(r.plan)},
                    {"replay-runs.txt", coord::render_replay_runs(r, coord::expand_jobs(c, 0))}};
  coord::run_report(coord::plan_records(r.plan, results), {}, a.out, ro, std::cout);
}

struct SimArgs {
  std::string campaign;
  std::vector<std::string> ledgers;
  int campaigns = 10000;
  double effect = 2.0;
  uint64_t seed = 1;
  double sd = 0;        // spread of the paired difference without a ledger
  double rate_gap = 1;  // points between consecutive rates' true validation means
  double val_sd = 0;    // s.d. of validation accuracy across seeds (points)
  double full_core_hours = 0;
  std::string out;
};

// Pooled s.d. (points) of validation accuracy across seeds within each (maps, arch, lr).
double measured_val_sd(const std::vector<coord::RunRecord>& records) {
  std::map<std::string, std::vector<double>> by;
  for (const auto& r : records)
    if (r.diverged.empty())
      by[std::to_string(r.maps) + r.arch + coord::format_double(r.lr)].push_back(100 *
                                                                                 r.val_accuracy);
  double ss = 0;
  int df = 0;
  for (const auto& [k, v] : by) {
    if (v.size() < 2) continue;
    const double m = coord::mean(v);
    for (double x : v) ss += (x - m) * (x - m);
    df += static_cast<int>(v.size()) - 1;
  }
  return df ? std::sqrt(ss / df) : 0;
}

// The sequential rule against the fixed design, per map count; fills the simulations.
void sequential_section(const coord::Campaign& c, const SimArgs& a,
                        const std::vector<coord::CellSpread>& spreads, std::ostringstream& o,
                        std::map<int, coord::SequentialSim>& under_null) {
  o << "\n## Sequential seeds, against the fixed " << c.seeds.size() << "-seed design\n\n"
    << "| maps | cells | effect | rejected, sequential | rejected, fixed | conclusions differ | "
       "mean seeds per arm | stopped at each look |\n|---|---|---|---|---|---|---|---|\n";
  std::map<int, std::vector<coord::CellSpread>> by_maps;
  for (const auto& s : spreads) by_maps[s.maps].push_back(s);
  for (const auto& [m, cells] : by_maps)
    for (double effect : {0.0, a.effect}) {
      const auto s = coord::simulate_sequential(c, cells, effect, a.campaigns,
                                                a.seed + static_cast<uint64_t>(m));
      if (effect == 0) under_null[m] = s;
      std::string stops;
      for (double x : s.stopped_at)
        stops += (stops.empty() ? "" : " / ") + coord::format_fixed(x, 3);
      o << "| " << m << " | " << s.cells << " | " << coord::format_fixed(effect, 1) << " | "
        << coord::format_fixed(s.reject_sequential, 4) << " | "
        << coord::format_fixed(s.reject_fixed, 4) << " | " << coord::format_fixed(s.disagree, 4)
        << " | " << coord::format_fixed(s.mean_seeds, 2) << " | " << stops << " |\n";
    }
  o << "\nUnder effect 0 the rejected share is the type I error per cell; under the effect "
       "it is the power. Cells are drawn independently (the real ones share runs).\n";
}

// The halving rule on a one-best-rate profile; returns its simulation.
coord::HalvingSim halving_section(const coord::Campaign& c, const SimArgs& a,
                                  const std::vector<coord::RunRecord>& records,
                                  std::ostringstream& o) {
  const double val_sd = a.val_sd > 0 ? a.val_sd : measured_val_sd(records);
  if (val_sd <= 0) throw InputError("simulate: give --val-sd POINTS or a --ledger with seeds");
  std::vector<double> means;
  for (size_t i = 0; i < c.lr.size(); ++i)
    means.push_back(-a.rate_gap *
                    std::abs(static_cast<double>(i) - static_cast<double>((c.lr.size() - 1) / 2)));
  o << "\n## Learning-rate halving\n\nTrue validation means " << coord::format_fixed(a.rate_gap, 2)
    << " points apart, one best rate (number " << (c.lr.size() - 1) / 2 + 1 << " of " << c.lr.size()
    << "); seed s.d. " << coord::format_fixed(val_sd, 2) << " points.\n\n";
  const auto h = coord::simulate_halving(c, means, val_sd, a.campaigns, a.seed);
  o << "| keeps the best rate | fixed design keeps it | runs per (maps, arch) | full grid runs | "
       "seeds of the chosen rate |\n|---|---|---|---|---|\n| "
    << coord::format_fixed(h.keep_best, 4) << " | " << coord::format_fixed(h.keep_best_fixed, 4)
    << " | " << coord::format_fixed(h.mean_runs, 2) << " | " << c.lr.size() * c.seeds.size()
    << " | " << coord::format_fixed(h.mean_final_seeds, 2) << " |\n";
  return h;
}

// Core-hours: a run's cost taken proportional to its map count, scaled so
// the full grid costs --full-core-hours.
void core_hours_section(const coord::Campaign& c, const SimArgs& a,
                        const std::map<int, coord::SequentialSim>& under_null,
                        const std::optional<coord::HalvingSim>& halving, std::ostringstream& o) {
  const double n = static_cast<double>(c.seeds.size());
  const double per_group_axes = [&] {
    double k = 1;
    for (const auto& [name, v] : c.axes) k *= static_cast<double>(v.size());
    return k;
  }();
  double full = 0, seq = 0, halv = 0, both = 0;
  for (int m : c.maps) {
    auto seeds_at = [&](const std::map<int, coord::SequentialSim>& sims) {
      if (sims.empty()) return n;
      auto it = sims.lower_bound(m);
      if (it == sims.end()) --it;
      return it->second.mean_seeds;
    };
    const double e_seeds = seeds_at(under_null);
    const double rates = static_cast<double>(c.lr.size());
    const double h_runs = !halving ? rates * n : halving->mean_runs;
    const double h_final = !halving ? n : halving->mean_final_seeds;
    const double w = m * per_group_axes * c.archs.size();
    full += w * rates * n;
    seq += w * rates * e_seeds;
    halv += w * (h_runs + (n - h_final));
    both += w * (h_runs + std::max(0.0, e_seeds - h_final));
  }
  auto hours = [&](double x) { return coord::format_fixed(a.full_core_hours * x / full, 1); };
  o << "\n## Estimated core-hours (runs weighted by map count; full grid "
    << coord::format_fixed(a.full_core_hours, 0) << ")\n\n| design | core-hours |\n|---|---|\n"
    << "| every run | " << hours(full) << " |\n"
    << "| sequential seeds only (no effect anywhere) | " << hours(seq) << " |\n"
    << "| halving only | " << hours(halv) << " |\n"
    << "| both | " << hours(both) << " |\n";
}

void simulate(const SimArgs& a) {
  const coord::Campaign c = coord::load_campaign(a.campaign);
  if (!c.adaptive.present)
    throw InputError(a.campaign + ": no [adaptive] table: nothing to simulate");
  if (a.campaigns < 100)
    throw InputError("simulate --campaigns: at least 100, got " + std::to_string(a.campaigns));
  std::vector<coord::RunRecord> records;
  for (auto& [id, r] : read_ledgers(a.ledgers)) records.push_back(r);
  std::vector<coord::CellSpread> spreads;
  coord::TableOptions opt;
  opt.paired = true;
  opt.alpha = c.alpha;
  if (!records.empty()) spreads = coord::measured_spreads(coord::build_tables(records, opt));
  // Only the cells the rule tests (adaptive.tables; a cell's name starts with its table id).
  if (!c.adaptive.tables.empty())
    spreads.erase(std::remove_if(spreads.begin(), spreads.end(),
                                 [&](const coord::CellSpread& s) {
                                   const std::string id = s.name.substr(0, s.name.find(' '));
                                   return std::find(c.adaptive.tables.begin(),
                                                    c.adaptive.tables.end(),
                                                    id) == c.adaptive.tables.end();
                                 }),
                  spreads.end());
  if (spreads.empty() && a.sd <= 0)
    throw InputError("simulate: give --ledger with paired BEL/NoBEL runs or --sd POINTS");
  if (spreads.empty())
    for (int m : c.maps) spreads.push_back({"any", m, a.sd});
  std::ostringstream o;
  o << "# Simulated adaptive campaigns: " << c.name << "\n\n"
    << a.campaigns << " campaigns per scenario, seed " << a.seed << ", spreads "
    << (records.empty() ? "given (--sd " + coord::format_fixed(a.sd, 2) + ")"
                        : "measured in " + std::to_string(records.size()) + " runs")
    << ".\n\n";
  for (const auto& s : coord::describe_adaptive(c)) o << "- " << s << "\n";
  std::map<int, coord::SequentialSim> under_null;
  if (c.adaptive.sequential) sequential_section(c, a, spreads, o, under_null);
  std::optional<coord::HalvingSim> halving;
  if (c.adaptive.halving) halving = halving_section(c, a, records, o);
  if (a.full_core_hours > 0) core_hours_section(c, a, under_null, halving, o);
  std::printf("%s", o.str().c_str());
  if (!a.out.empty()) write_file_atomically(a.out, o.str());
}

}  // namespace

void add_adaptive_commands(CLI::App& app) {
  auto* rp = app.add_subcommand(
      "replay",
      "Play an adaptive campaign against ledgers holding its full grid, without training");
  auto ra = std::make_shared<ReplayArgs>();
  rp->add_option("campaign", ra->campaign, "Campaign file (TOML) with an [adaptive] table")
      ->required();
  rp->add_option("--ledger", ra->ledgers, "Ledger holding runs of the full grid (repeatable)")
      ->required();
  rp->add_option("--out", ra->out, "Write the report of the runs used and replay.md here");
  rp->callback([ra] { replay(*ra); });

  auto* sm = app.add_subcommand(
      "simulate", "Type I error, power and cost of an adaptive campaign's rules, by Monte Carlo");
  auto sa = std::make_shared<SimArgs>();
  sm->add_option("campaign", sa->campaign, "Campaign file (TOML) with an [adaptive] table")
      ->required();
  sm->add_option("--ledger", sa->ledgers, "Ledger whose runs give the spreads (repeatable)");
  sm->add_option("--campaigns", sa->campaigns, "Campaigns simulated per scenario")
      ->capture_default_str();
  sm->add_option("--effect", sa->effect,
                 "True BEL - NoBEL difference of the power scenario (points)")
      ->capture_default_str();
  sm->add_option("--seed", sa->seed, "Seed of the draws")->capture_default_str();
  sm->add_option("--sd", sa->sd, "Spread of the paired difference (points) without a ledger");
  sm->add_option("--rate-gap", sa->rate_gap,
                 "Points between neighbouring rates' true validation means (halving)")
      ->capture_default_str();
  sm->add_option("--val-sd", sa->val_sd,
                 "Seed s.d. of validation accuracy (points; default: measured)");
  sm->add_option("--full-core-hours", sa->full_core_hours,
                 "Core-hours of the full grid, to estimate each design's");
  sm->add_option("-o,--out", sa->out, "Also write the Markdown here");
  sm->callback([sa] { simulate(*sa); });
}

}  // namespace tom::workers
