#include "coordinator/analysis/tables.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include <gtest/gtest.h>

#include "sim/base/error.h"
#include "sim/base/rng.h"

namespace tom::coord {
namespace {

// A synthetic campaign: accuracy grows with maps, peaks at lr 0.0005, bel adds `gain`
// points; seed noise is normal with s.d. `noise` points (Box–Muller on a seeded Rng).
struct Synth {
  std::vector<int> maps = {5, 25, 120};
  std::vector<double> lrs = {0.00015, 0.0005, 0.001};
  int seeds = 6;
  double gain = 4.0, noise = 1.5;
  bool neglected = true, aligned = true, agents = true;
  std::vector<std::string> min_history = {"0"};
};

double normal(tom::sim::Rng& rng) {
  const double u1 = 1.0 - rng.uniform(), u2 = rng.uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

std::vector<RunRecord> make_runs(const Synth& s, uint64_t seed) {
  tom::sim::Rng rng(seed);
  std::vector<RunRecord> out;
  for (const auto& mh : s.min_history)
    for (int m : s.maps)
      for (const char* arch : {"bel", "nobel"})
        for (double lr : s.lrs)
          for (int sd = 1; sd <= s.seeds; ++sd) {
            RunRecord r;
            r.arch = arch;
            r.lr = lr;
            r.maps = m;
            r.seed = sd;
            r.job_id = "j-" + mh + "-" + std::to_string(m) + "-" + arch + "-" + format_double(lr) +
                       "-" + std::to_string(sd);
            r.params = {{"arch", arch},
                        {"lr", format_double(lr)},
                        {"maps", std::to_string(m)},
                        {"min_history", mh},
                        {"agent", "250"}};
            const double lr_pen = 1.5 * std::pow(std::log(lr / 0.0005), 2);
            const double base = 30 + 8 * std::log10(m) - lr_pen + (r.arch == "bel" ? s.gain : 0);
            auto acc = [&](double offset) {
              return std::clamp((base + offset + s.noise * normal(rng)) / 100.0, 0.0, 1.0);
            };
            r.val_accuracy = acc(2);
            r.epochs_run = 20;
            r.accuracy["global"] = acc(0);
            r.accuracy["hidden"] = acc(-6 + (r.arch == "bel" ? 2 : 0));
            for (int k = 1; k <= 3; ++k)
              for (const char* seen : {"seen", "unseen"}) {
                if (s.neglected)
                  r.accuracy["neglected-" + std::to_string(k) + "-" + seen] = acc(-2 * k);
                if (s.aligned)
                  r.accuracy["aligned-" + std::to_string(k) + "-" + seen] = acc(-3 * k);
              }
            if (s.agents)
              for (int sims : {25, 250, 50, 150})
                r.accuracy["agent-" + std::to_string(sims)] = acc(-sims / 50.0);
            for (const auto& [c, v] : r.accuracy) r.samples[c] = 1000;
            out.push_back(r);
          }
  return out;
}

const Table* find_table(const TableSet& set, TableKind kind) {
  for (const auto& t : set.tables)
    if (t.kind == kind) return &t;
  return nullptr;
}

TEST(Tables, BestLearningRateHasTheHighestMeanValidationAccuracy) {
  std::vector<RunRecord> runs;
  auto add = [&](const char* arch, double lr, int seed, double val) {
    RunRecord r;
    r.job_id = std::string(arch) + format_double(lr) + "-" + std::to_string(seed);
    r.arch = arch;
    r.lr = lr;
    r.maps = 25;
    r.seed = seed;
    r.val_accuracy = val;
    r.accuracy["global"] = val;
    runs.push_back(r);
  };
  add("bel", 0.001, 1, 0.50);  // best single run, but the mean is lower
  add("bel", 0.001, 2, 0.30);
  add("bel", 0.0005, 1, 0.42);
  add("bel", 0.0005, 2, 0.44);
  add("nobel", 0.0005, 1, 0.40);  // tie between the two rates: the smaller wins
  add("nobel", 0.001, 1, 0.40);
  const auto sets = build_tables(runs);
  ASSERT_EQ(sets.size(), 1u);
  const BestLr* bel = find_best_lr(sets[0], 25, "bel");
  ASSERT_NE(bel, nullptr);
  EXPECT_EQ(bel->lr, 0.0005);
  EXPECT_NEAR(bel->mean_val_accuracy, 0.43, 1e-12);
  EXPECT_EQ(bel->seeds, 2);
  ASSERT_EQ(bel->candidates.size(), 2u);
  EXPECT_NEAR(bel->candidates[1].mean_val_accuracy, 0.40, 1e-12);
  EXPECT_EQ(find_best_lr(sets[0], 25, "nobel")->lr, 0.0005);
  EXPECT_EQ(find_best_lr(sets[0], 5, "bel"), nullptr);
  const Cell c = compare_condition(sets[0], 25, "global");
  EXPECT_EQ(c.bel_jobs, (std::vector<std::string>{"bel0.0005-1", "bel0.0005-2"}));
  EXPECT_NEAR(c.bel.mean, 43.0, 1e-12);
}

TEST(Tables, EveryCellIsTheStatisticsOfTheBestRateRuns) {
  const auto runs = make_runs(Synth{}, 42);
  const auto sets = build_tables(runs);
  ASSERT_EQ(sets.size(), 1u);
  const TableSet& set = sets[0];
  EXPECT_EQ(set.label, "");
  ASSERT_EQ(set.tables.size(), 5u);
  // The runs report no phases, no hidden-history and no viewed-K: those tables say so.
  EXPECT_EQ(set.omitted.size(), 3u);
  const Table* neg = find_table(set, TableKind::kNeglected);
  ASSERT_NE(neg, nullptr);
  ASSERT_EQ(neg->rows.size(), 3u * 6u);
  const TableRow& row = neg->rows[7];  // 25 maps, k = 1, not seen
  EXPECT_EQ(row.keys, (std::vector<std::string>{"25", "1", "not seen"}));
  EXPECT_EQ(row.cell.condition, "neglected-1-unseen");
  std::vector<double> bel, nobel;
  for (const auto& r : runs) {
    if (r.maps != 25) continue;
    if (r.arch == "bel" && r.lr == *row.cell.bel_lr)
      bel.push_back(100 * r.accuracy.at(row.cell.condition));
    if (r.arch == "nobel" && r.lr == *row.cell.nobel_lr)
      nobel.push_back(100 * r.accuracy.at(row.cell.condition));
  }
  ASSERT_EQ(bel.size(), 6u);
  EXPECT_EQ(row.cell.bel.mean, mean(bel));
  EXPECT_EQ(*row.cell.nobel.variance, *sample_variance(nobel));
  EXPECT_EQ(*row.cell.diff, mean(bel) - mean(nobel));
  EXPECT_EQ(*row.cell.test.p, *welch_t_test(bel, nobel).p);
  EXPECT_EQ(row.cell.significant, *row.cell.test.p < 0.05);
}

TEST(Tables, AgentRowsListSimulationCountsFromMostToFewest) {
  const auto sets = build_tables(make_runs(Synth{}, 5));
  const Table* t = find_table(sets[0], TableKind::kAgents);
  ASSERT_NE(t, nullptr);
  ASSERT_EQ(t->rows.size(), 12u);
  EXPECT_EQ(t->key_names, (std::vector<std::string>{"Train maps", "Test actor sims"}));
  EXPECT_EQ(t->rows[0].keys, (std::vector<std::string>{"5", "250"}));
  EXPECT_EQ(t->rows[3].keys, (std::vector<std::string>{"5", "25"}));
  EXPECT_EQ(t->rows[4].cell.condition, "agent-250");
}

TEST(Tables, ExtraGridAxesGiveOneLabelledTableSetEach) {
  Synth s;
  s.min_history = {"2", "0", "10"};
  s.maps = {5, 25};
  s.seeds = 3;
  const auto sets = build_tables(make_runs(s, 9));
  ASSERT_EQ(sets.size(), 3u);
  EXPECT_EQ(sets[0].label, "min_history=0");  // numeric order, not text order
  EXPECT_EQ(sets[1].label, "min_history=2");
  EXPECT_EQ(sets[2].label, "min_history=10");
  EXPECT_EQ(sets[2].axes.at("min_history"), "10");
  for (const auto& set : sets) {
    EXPECT_EQ(set.runs.size(), 2u * 2u * 3u * 3u);  // maps x arch x lr x seeds; agent is constant
    for (const auto& r : set.runs)
      EXPECT_EQ(r.params.at("min_history"), set.axes.at("min_history"));
  }
  const std::string md = render_markdown(sets);
  EXPECT_NE(md.find("## Results for min_history=10"), std::string::npos);
  TableOptions opt;
  opt.ignore_params = {"min_history"};
  EXPECT_EQ(build_tables(make_runs(s, 9), opt).size(), 1u);
}

TEST(Tables, TheTrainingDatasetIdOfADescriptorDoesNotSplitTheTables) {
  // jobs.h trainer descriptors carry "kind" and "train_dataset" (one id per map count).
  auto runs = make_runs(Synth{}, 10);
  for (auto& r : runs) {
    r.params["kind"] = "train";
    r.params["train_dataset"] = "plan-" + std::to_string(r.maps * 7919);
  }
  const auto sets = build_tables(runs);
  ASSERT_EQ(sets.size(), 1u);
  EXPECT_EQ(sets[0].label, "");
  EXPECT_EQ(map_counts(sets[0]), (std::vector<int>{5, 25, 120}));
}

TEST(Tables, MissingConditionsLeaveTheirTablesOutWithAReason) {
  Synth s;
  s.neglected = s.aligned = s.agents = false;
  const auto sets = build_tables(make_runs(s, 3));
  ASSERT_EQ(sets[0].tables.size(), 2u);
  ASSERT_EQ(sets[0].omitted.size(), 6u);
  EXPECT_EQ(sets[0].omitted[2],
            "Table 3. Neglected (stood-on) distractors: target accuracy (%) left out: no run "
            "reports the \"neglected-K-seen\" / \"neglected-K-unseen\" conditions.");
  const std::string md = render_markdown(sets);
  EXPECT_NE(md.find("### Table 2. Hidden-target accuracy (%)"), std::string::npos);
  EXPECT_EQ(md.find("### Table 3"), std::string::npos);
  EXPECT_NE(md.find("Table 5. Different test agents: target accuracy (%) left out"),
            std::string::npos);
  EXPECT_NE(render_latex(sets).find("% Table 4. Aligned"), std::string::npos);
}

TEST(Tables, OneSeedShowsNotAvailableInsteadOfAPValue) {
  Synth s;
  s.seeds = 1;
  s.maps = {25};
  const auto sets = build_tables(make_runs(s, 1));
  const Cell& c = sets[0].tables[0].rows[0].cell;
  EXPECT_FALSE(c.test.p.has_value());
  EXPECT_FALSE(c.significant);
  EXPECT_EQ(format_p(c.test), "n/a");
  const std::string md = render_markdown(sets);
  EXPECT_NE(md.find("-1.64 | n/a |   1/1 |"), std::string::npos) << md;
  EXPECT_NE(md.find("n/a: fewer than 2 seeds"), std::string::npos);
  EXPECT_EQ(md.find("nan"), std::string::npos);
}

TEST(Tables, IdenticalSeedsRenderWithoutNaNAnywhere) {
  Synth s;
  s.noise = 0;
  s.lrs = {0.0005};
  s.maps = {25};
  s.gain = 0;
  const auto sets = build_tables(make_runs(s, 1));
  const Cell& c = sets[0].tables[0].rows[0].cell;
  EXPECT_TRUE(c.test.degenerate);
  EXPECT_EQ(*c.test.p, 1.0);
  EXPECT_EQ(*c.bel.variance, 0.0);
  EXPECT_EQ(format_diff(c.diff), "+0.00");
  for (const std::string& text : {render_markdown(sets), render_tables_csv(sets),
                                  render_latex(sets), render_html_tables(sets)}) {
    EXPECT_EQ(text.find("nan"), std::string::npos);
    EXPECT_EQ(text.find("inf"), std::string::npos);
  }
  EXPECT_NE(render_markdown(sets).find("1 (z)"), std::string::npos);
}

TEST(Tables, SignificantDifferencesAreMarkedInEveryFormat) {
  Synth s;
  s.gain = 10;
  s.noise = 1;
  s.maps = {25};
  const auto sets = build_tables(make_runs(s, 2));
  const Cell& c = sets[0].tables[0].rows[0].cell;
  ASSERT_TRUE(c.significant);
  EXPECT_EQ(format_p(c.test), "<0.001");
  EXPECT_NE(render_markdown(sets).find("<0.001 *"), std::string::npos);
  EXPECT_NE(render_latex(sets).find("\\textbf{$<$0.001}"), std::string::npos);
  EXPECT_NE(render_html_tables(sets).find("<tr class=\"sig\">"), std::string::npos);
  EXPECT_NE(render_tables_csv(sets).find(",true,false\n"), std::string::npos);
}

TEST(Tables, PairedOptionPairsRunsBySeed) {
  Synth s;
  s.maps = {25};
  const auto runs = make_runs(s, 8);
  TableOptions opt;
  opt.paired = true;
  const auto sets = build_tables(runs, opt);
  const Cell& c = sets[0].tables[0].rows[0].cell;
  EXPECT_TRUE(c.paired);
  std::map<int, double> bel, nobel;
  for (const auto& r : runs) {
    if (r.arch == "bel" && r.lr == *c.bel_lr) bel[r.seed] = 100 * r.accuracy.at("global");
    if (r.arch == "nobel" && r.lr == *c.nobel_lr) nobel[r.seed] = 100 * r.accuracy.at("global");
  }
  std::vector<std::pair<double, double>> pairs;
  for (const auto& [seed, v] : bel) pairs.emplace_back(v, nobel.at(seed));
  EXPECT_EQ(*c.test.p, *paired_t_test(pairs).p);
  EXPECT_EQ(*c.test.df, 5.0);
  EXPECT_NE(render_markdown(sets, opt).find("paired t-test by seed"), std::string::npos);
}

TEST(Tables, OnlyOneArchitectureGivesRowsWithoutADifference) {
  auto runs = make_runs(Synth{}, 4);
  runs.erase(std::remove_if(runs.begin(), runs.end(),
                            [](const RunRecord& r) { return r.arch == "nobel"; }),
             runs.end());
  const auto sets = build_tables(runs);
  const Cell& c = sets[0].tables[0].rows[0].cell;
  EXPECT_FALSE(c.diff.has_value());
  EXPECT_FALSE(c.test.p.has_value());
  EXPECT_FALSE(c.nobel_lr.has_value());
  EXPECT_NE(render_markdown(sets).find("n/a"), std::string::npos);
}

TEST(Tables, NoRecordsIsAnInputError) {
  EXPECT_THROW(build_tables({}), tom::InputError);
}

TEST(Tables, LatexRowsHaveAsManyCellsAsTheColumnSpec) {
  const auto sets = build_tables(make_runs(Synth{}, 6));
  const std::string tex = render_latex(sets);
  std::istringstream in(tex);
  std::string line;
  size_t columns = 0;
  int begins = 0, ends = 0, rows = 0;
  while (std::getline(in, line)) {
    if (line.find("\\begin{table}") != std::string::npos) ++begins;
    if (line.find("\\end{table}") != std::string::npos) ++ends;
    const auto spec = line.find("\\begin{tabular}{");
    if (spec != std::string::npos) {
      const std::string s = line.substr(spec + 16, line.find('}', spec + 16) - spec - 16);
      columns = std::count(s.begin(), s.end(), 'r');
      continue;
    }
    const bool data_row = line.size() > 2 && line.compare(line.size() - 2, 2, "\\\\") == 0 &&
                          line.find("multicolumn") == std::string::npos;
    if (data_row) {
      EXPECT_EQ(static_cast<size_t>(std::count(line.begin(), line.end(), '&')) -
                    (line.find("\\&") != std::string::npos ? 1 : 0),
                columns - 1)
          << line;
      ++rows;
    }
  }
  EXPECT_EQ(begins, 5);
  EXPECT_EQ(ends, 5);
  EXPECT_EQ(rows, 5 + 3 + 3 + 18 + 18 + 12);  // header rows + data rows
  EXPECT_NE(tex.find("\\toprule"), std::string::npos);
  EXPECT_NE(tex.find("\\cmidrule(lr){2-4} \\cmidrule(lr){5-7}"), std::string::npos);
}

TEST(Tables, TableCsvKeepsFullPrecision) {
  const auto sets = build_tables(make_runs(Synth{}, 7));
  const std::string csv = render_tables_csv(sets);
  const Cell& c = sets[0].tables[0].rows[1].cell;
  EXPECT_NE(csv.find("," + format_double(c.bel.mean) + ","), std::string::npos);
  EXPECT_NE(csv.find("," + format_double(*c.test.p) + ","), std::string::npos);
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 1 + 3 + 3 + 18 + 18 + 12);
}

// Adds what sps::evaluate reports since bounds and phases: the global condition per
// phase, hidden-history, viewed-K, and the ideal-observer bounds (which depend on the
// placement seed, not on the arch).
std::vector<RunRecord> with_bounds(std::vector<RunRecord> runs) {
  for (auto& r : runs) {
    const double acc = r.accuracy.at("global");
    r.accuracy["global@unseen"] = acc * 0.8;
    r.accuracy["global@sighting"] = std::min(1.0, acc * 1.6);
    r.accuracy["global@later"] = std::min(1.0, acc * 2.0);
    r.accuracy["hidden-history"] = r.accuracy.at("hidden") * 0.9;
    r.accuracy["viewed-2-seen"] = acc;
    for (const auto& [k, v] : r.accuracy) r.samples[k] = 500;
    r.ceiling["global"] = 0.5 + 0.01 * r.seed;
    r.bound_history["global"] = 0.6 + 0.01 * r.seed;
    r.ceiling["global@unseen"] = 0.4 + 0.001 * r.seed;
    r.ceiling["global@sighting"] = 0.86;
    r.ceiling["global@later"] = 1.0;
    r.bound["global"] = 0.99;  // the window observer told the phase: no table shows it
  }
  return runs;
}

TEST(Tables, TheBoundOfACellIsTheMeanOverTheRunsBehindIt) {
  const auto runs = with_bounds(make_runs(Synth{}, 42));
  const auto sets = build_tables(runs);
  const Table* global = find_table(sets[0], TableKind::kGlobal);
  ASSERT_NE(global, nullptr);
  const Cell& c = global->rows[1].cell;  // 25 maps
  std::vector<double> b, h;
  for (const auto& r : runs)
    if (r.maps == 25 &&
        ((r.arch == "bel" && r.lr == *c.bel_lr) || (r.arch == "nobel" && r.lr == *c.nobel_lr))) {
      b.push_back(100 * r.ceiling.at("global"));
      h.push_back(100 * r.bound_history.at("global"));
    }
  ASSERT_EQ(b.size(), 12u);
  EXPECT_DOUBLE_EQ(*c.bound, mean(b));
  EXPECT_DOUBLE_EQ(*c.bound_history, mean(h));
  const std::string md = render_markdown(sets);
  EXPECT_NE(md.find("| Bound | Told bound |"), std::string::npos);
  EXPECT_NE(md.find("Bound: the reachable bound on the same samples"), std::string::npos);
  EXPECT_NE(md.find(format_percent(c.bound)), std::string::npos);
  EXPECT_NE(md.find("Read a net as \"mean / bound\""), std::string::npos);
  EXPECT_NE(render_html_tables(sets).find("<th colspan=\"2\">Bound</th>"), std::string::npos);
}

TEST(Tables, ThePhaseTableHasOneRowPerMapCountAndPhaseWithItsBound) {
  const auto runs = with_bounds(make_runs(Synth{}, 5));
  const auto sets = build_tables(runs);
  const Table* ph = find_table(sets[0], TableKind::kPhases);
  ASSERT_NE(ph, nullptr);
  EXPECT_EQ(ph->key_names, (std::vector<std::string>{"Train maps", "Phase"}));
  ASSERT_EQ(ph->rows.size(), 3u * 3u);  // 3 map counts x (unseen, sighting, later); no final
  EXPECT_EQ(ph->rows[4].keys, (std::vector<std::string>{"25", "sighting"}));
  EXPECT_EQ(ph->rows[4].cell.condition, "global@sighting");
  EXPECT_DOUBLE_EQ(*ph->rows[4].cell.bound, 86.0);
  EXPECT_FALSE(ph->rows[4].cell.bound_history.has_value());
  std::vector<double> bel;
  for (const auto& r : runs)
    if (r.maps == 25 && r.arch == "bel" && r.lr == *ph->rows[4].cell.bel_lr)
      bel.push_back(100 * r.accuracy.at("global@sighting"));
  EXPECT_EQ(ph->rows[4].cell.bel.mean, mean(bel));
  const std::string csv = render_tables_csv(sets);
  EXPECT_NE(csv.find("phases,global,sighting,25,"), std::string::npos);
}

TEST(Tables, ViewedAndHiddenHistoryReadingsGetTablesOfTheirOwn) {
  const auto sets = build_tables(with_bounds(make_runs(Synth{}, 8)));
  const Table* hh = find_table(sets[0], TableKind::kHiddenHistory);
  const Table* viewed = find_table(sets[0], TableKind::kViewed);
  ASSERT_NE(hh, nullptr);
  ASSERT_NE(viewed, nullptr);
  EXPECT_EQ(viewed->rows.size(), 3u);  // viewed-2-seen at 3 map counts
  EXPECT_EQ(viewed->rows[0].keys, (std::vector<std::string>{"5", "2", "seen"}));
  EXPECT_TRUE(sets[0].omitted.empty());
  const std::string md = render_markdown(sets);
  EXPECT_NE(md.find("Table 3b. Viewed distractors (the first release's neglected reading)"),
            std::string::npos);
  EXPECT_NE(md.find("Table 2b. Hidden target, whole-history reading"), std::string::npos);
}

TEST(Tables, RunsWithoutBoundsRenderWithEmptyBoundCellsAndANote) {
  const auto sets = build_tables(make_runs(Synth{}, 9));
  const Cell& c = sets[0].tables[0].rows[0].cell;
  EXPECT_FALSE(c.bound.has_value());
  const std::string md = render_markdown(sets);
  EXPECT_NE(md.find("Bound n/a: these runs' metrics carry no reachable bound"), std::string::npos);
  EXPECT_NE(render_latex(sets).find("--: no bound in these runs' metrics."), std::string::npos);
  // The CSV leaves the bound cells empty rather than writing a number.
  const std::string csv = render_tables_csv(sets);
  const size_t start = csv.find('\n') + 1;
  const std::string row = csv.substr(start, csv.find('\n', start) - start);
  EXPECT_NE(row.find(format_double(c.nobel.variance.value()) + ",,,"), std::string::npos) << row;
}

}  // namespace
}  // namespace tom::coord

namespace tom::coord {
namespace {

TEST(Tables, DivergedRunsShowInTheSeedsColumnAndInNoMean) {
  Synth s;
  s.maps = {5};
  std::vector<RunRecord> runs = make_runs(s, 3);
  const TableSet clean = build_tables(runs).front();
  const Cell before = find_table(clean, TableKind::kGlobal)->rows[0].cell;
  ASSERT_TRUE(before.bel_lr);
  // Two more bel seeds at the chosen rate, diverged: no accuracy at all.
  for (int sd : {7, 8}) {
    RunRecord r = runs.front();
    r.lr = *before.bel_lr;
    r.seed = sd;
    r.job_id = "diverged-" + std::to_string(sd);
    r.params["lr"] = format_double(r.lr);
    r.accuracy.clear();
    r.samples.clear();
    r.val_accuracy = 0;
    r.diverged = "epoch 2, target loss";
    runs.push_back(r);
  }
  const auto sets = build_tables(runs);
  ASSERT_EQ(sets.size(), 1u);
  const Cell& c = find_table(sets[0], TableKind::kGlobal)->rows[0].cell;
  EXPECT_EQ(c.bel_diverged, 2);
  EXPECT_EQ(c.nobel_diverged, 0);
  EXPECT_EQ(c.bel.n, before.bel.n);
  EXPECT_DOUBLE_EQ(c.bel.mean, before.bel.mean) << "a diverged run changed the mean";
  EXPECT_EQ(c.bel_lr, before.bel_lr) << "a diverged run changed the learning rate chosen";
  const std::string md = render_markdown(sets);
  EXPECT_NE(md.find(std::to_string(c.bel.n) + "/" + std::to_string(c.nobel.n) + " (+2/0 diverged)"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("left out of every mean and test"), std::string::npos) << md;
  EXPECT_NE(md.find("2 run(s) diverged"), std::string::npos) << md;
  EXPECT_NE(md.find("seed 7 (epoch 2, target loss)"), std::string::npos) << md;
}

}  // namespace
}  // namespace tom::coord
