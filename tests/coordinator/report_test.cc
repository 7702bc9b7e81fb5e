#include "coordinator/analysis/report.h"

#include <dlfcn.h>
#include <zlib.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <gtest/gtest.h>

#include "coordinator/analysis/stats.h"
#include "coordinator/campaign/campaign.h"
#include "coordinator/campaign/jobs.h"
#include "sim/base/error.h"
#include "sim/base/rng.h"
#include "tests/headless_chromium.h"
#include "tests/support/files.h"

namespace tom::coord {
namespace {

namespace fs = std::filesystem;

double normal(tom::sim::Rng& rng) {
  const double u1 = 1.0 - rng.uniform(), u2 = rng.uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

// A small campaign with every condition; `extra` adds a second min_history value.
std::vector<RunRecord> campaign(uint64_t seed, bool extra = false) {
  tom::sim::Rng rng(seed);
  std::vector<RunRecord> out;
  for (const char* mh : extra ? std::vector<const char*>{"0", "3"} : std::vector<const char*>{"0"})
    for (int maps : {5, 25, 120})
      for (const char* arch : {"bel", "nobel"})
        for (double lr : {0.00015, 0.0005, 0.001})
          for (int s = 1; s <= 5; ++s) {
            RunRecord r;
            r.arch = arch;
            r.lr = lr;
            r.maps = maps;
            r.seed = s;
            r.job_id = std::string(arch) + "-" + std::to_string(maps) + "-" + format_double(lr) +
                       "-s" + std::to_string(s) + "-mh" + mh;
            r.params = {{"arch", arch},
                        {"lr", format_double(lr)},
                        {"maps", std::to_string(maps)},
                        {"min_history", mh}};
            const double base = 28 + 7 * std::log10(maps) -
                                1.2 * std::pow(std::log(lr / 0.0005), 2) +
                                (r.arch == "bel" ? 3.0 : 0.0);
            auto acc = [&](double off) {
              return std::clamp((base + off + 1.5 * normal(rng)) / 100.0, 0.0, 1.0);
            };
            r.val_accuracy = acc(1);
            r.epochs_run = 12;
            for (int e = 0; e < 12; ++e)
              r.val_curve.push_back(std::clamp(
                  r.val_accuracy * (1 - std::exp(-0.4 * (e + 1))) + 0.005 * normal(rng), 0.0, 1.0));
            r.accuracy["global"] = acc(0);
            r.accuracy["hidden"] = acc(-5);
            for (int k = 1; k <= 3; ++k)
              for (const char* seen : {"seen", "unseen"}) {
                r.accuracy["neglected-" + std::to_string(k) + "-" + seen] = acc(-k);
                r.accuracy["aligned-" + std::to_string(k) + "-" + seen] = acc(-2 * k);
              }
            for (int sims : {250, 150, 50, 25})
              r.accuracy["agent-" + std::to_string(sims)] = acc(-30.0 / std::sqrt(sims));
            r.accuracy["global@unseen"] = acc(-8);
            r.accuracy["global@sighting"] = acc(25);
            for (const auto& [c, v] : r.accuracy) r.samples[c] = 900 + rng.range(0, 200);
            // The bound depends on the placement seed only (the same for both archs).
            r.ceiling["global"] = 0.5 + 0.002 * s;
            r.bound_history["global"] = 0.6 + 0.002 * s;
            r.ceiling["global@unseen"] = 0.42 + 0.001 * s;
            r.ceiling["global@sighting"] = 0.85 + 0.001 * s;
            r.extras["next_action_accuracy"] = acc(-10);
            out.push_back(r);
          }
  return out;
}

// Named, so GCC 12 does not warn about a braced temporary's std::set (a false positive).
const ReportOptions kDefaults;

// A folder path with nothing at it: write_report creates the folder.
fs::path fresh_dir(const std::string& name) {
  return test::scratch_path("report_" + name);
}

using test::slurp;

// Splits a CSV without quoted fields (what the synthetic campaign produces).
std::vector<std::vector<std::string>> simple_csv(const std::string& text) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::string cell;
    std::istringstream ls(line);
    while (std::getline(ls, cell, ',')) f.push_back(cell);
    if (!line.empty() && line.back() == ',') f.push_back("");
    rows.push_back(f);
  }
  return rows;
}

TEST(Report, WritesEveryFileAndReturnsTheMarkdown) {
  const fs::path dir = fresh_dir("all_files");
  const ReportResult res = write_report(campaign(1), kDefaults, dir.string());
  for (const char* f : {"results.csv", "tables.md", "tables.csv", "tables.tex", "index.html",
                        "accuracy_global.svg", "accuracy_hidden.svg", "gain_main.svg",
                        "gain_neglected.svg", "gain_aligned.svg", "learning_curves.svg"}) {
    EXPECT_TRUE(fs::is_regular_file(dir / f)) << f;
    EXPECT_GT(fs::file_size(dir / f), 200u) << f;
    EXPECT_NE(std::find(res.files.begin(), res.files.end(), f), res.files.end()) << f;
  }
  EXPECT_EQ(res.files.back(), "index.html");
  EXPECT_EQ(slurp(dir / "tables.md"), res.markdown);
  for (const char* t : {"Table 1.", "Table 2.", "Table 3.", "Table 4.", "Table 5."})
    EXPECT_NE(res.markdown.find(t), std::string::npos) << t;
}

TEST(Report, RunsOfOneGridPointUnderDifferentSettingsAreFlaggedAboveTheTables) {
  std::vector<RunRecord> runs = campaign(1);
  for (RunRecord& r : runs) r.settings = nlohmann::json{{"patience", 8}, {"gamma", 0.5}}.dump();
  ReportResult res = write_report(runs, kDefaults, fresh_dir("same_settings").string());
  EXPECT_EQ(res.markdown.find("different settings"), std::string::npos);

  runs[0].settings = nlohmann::json{{"patience", 15}, {"gamma", 0.5}}.dump();
  const fs::path dir = fresh_dir("mixed_settings");
  res = write_report(runs, kDefaults, dir.string());
  const auto warn = res.markdown.find("**Warning: runs at the same grid point ran under different");
  ASSERT_NE(warn, std::string::npos) << res.markdown.substr(0, 400);
  EXPECT_LT(warn, res.markdown.find("Table 1.")) << "the warning comes before the tables";
  EXPECT_NE(res.markdown.find(": patience 15 (1 run), 8 ("), std::string::npos)
      << res.markdown.substr(0, 600);
  EXPECT_NE(slurp(dir / "index.html").find("ran under different settings"), std::string::npos);
}

TEST(Report, IndexHtmlIsSelfContained) {
  const fs::path dir = fresh_dir("self_contained");
  write_report(campaign(2), kDefaults, dir.string());
  std::string html = slurp(dir / "index.html");
  EXPECT_EQ(html.rfind("<!DOCTYPE html>", 0), 0u);
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(html.find("<link"), std::string::npos);
  EXPECT_EQ(html.find(" src="), std::string::npos);
  // The only URL is the SVG namespace name, which is never fetched.
  for (size_t at = html.find("xmlns=\"http://www.w3.org/2000/svg\""); at != std::string::npos;
       at = html.find("xmlns=\"http://www.w3.org/2000/svg\""))
    html.erase(at, 34);
  EXPECT_EQ(html.find("http"), std::string::npos);
  size_t svgs = 0;
  for (size_t at = html.find("<svg "); at != std::string::npos; at = html.find("<svg ", at + 1))
    ++svgs;
  EXPECT_EQ(svgs, 6u);  // 2 accuracy, 3 gain, 1 learning-curve plots, inline
}

// The traceability check: rebuild Table 1 from results.csv alone, with its own
// parsing and learning-rate choice, and compare with tables.csv and tables.md.
TEST(Report, GlobalTableCanBeRecomputedFromResultsCsv) {
  const fs::path dir = fresh_dir("recompute");
  const ReportResult res = write_report(campaign(3), kDefaults, dir.string());
  const auto rows = simple_csv(slurp(dir / "results.csv"));
  ASSERT_GT(rows.size(), 1u);
  std::map<std::string, size_t> col;
  for (size_t i = 0; i < rows[0].size(); ++i) col[rows[0][i]] = i;
  // (maps, arch) -> lr -> [(val, global accuracy %)]
  std::map<std::pair<int, std::string>, std::map<double, std::vector<std::pair<double, double>>>>
      runs;
  for (size_t i = 1; i < rows.size(); ++i) {
    const auto& r = rows[i];
    runs[{std::stoi(r[col.at("maps")]), r[col.at("arch")]}][std::stod(r[col.at("lr")])].push_back(
        {std::stod(r[col.at("val_accuracy")]), 100 * std::stod(r[col.at("accuracy:global")])});
  }
  auto best = [&](int maps, const std::string& arch, double& lr_out) {
    double best_mean = -1;
    std::vector<double> acc;
    for (const auto& [lr, v] : runs.at({maps, arch})) {
      double m = 0;
      for (const auto& x : v) m += x.first / static_cast<double>(v.size());
      if (m > best_mean + 1e-12) {
        best_mean = m;
        lr_out = lr;
        acc.clear();
        for (const auto& x : v) acc.push_back(x.second);
      }
    }
    return acc;
  };
  const auto table = simple_csv(slurp(dir / "tables.csv"));
  std::map<std::string, size_t> tc;
  for (size_t i = 0; i < table[0].size(); ++i) tc[table[0][i]] = i;
  int checked = 0;
  for (size_t i = 1; i < table.size(); ++i) {
    const auto& t = table[i];
    if (t[tc.at("table")] != "global") continue;
    const int maps = std::stoi(t[tc.at("maps")]);
    double lr_bel = 0, lr_nobel = 0;
    const std::vector<double> bel = best(maps, "bel", lr_bel);
    const std::vector<double> nobel = best(maps, "nobel", lr_nobel);
    double mb = 0, mn = 0, vb = 0;
    for (double x : bel) mb += x / static_cast<double>(bel.size());
    for (double x : nobel) mn += x / static_cast<double>(nobel.size());
    for (double x : bel) vb += (x - mb) * (x - mb) / static_cast<double>(bel.size() - 1);
    EXPECT_EQ(std::stod(t[tc.at("bel_lr")]), lr_bel);
    EXPECT_EQ(std::stod(t[tc.at("nobel_lr")]), lr_nobel);
    EXPECT_EQ(std::stoi(t[tc.at("bel_n")]), 5);
    EXPECT_NEAR(std::stod(t[tc.at("bel_mean")]), mb, 1e-9);
    EXPECT_NEAR(std::stod(t[tc.at("nobel_mean")]), mn, 1e-9);
    EXPECT_NEAR(std::stod(t[tc.at("bel_var")]), vb, 1e-9);
    EXPECT_NEAR(std::stod(t[tc.at("diff")]), mb - mn, 1e-9);
    EXPECT_NEAR(std::stod(t[tc.at("p")]), *welch_t_test(bel, nobel).p, 1e-12);
    char text[32];
    std::snprintf(text, sizeof text, "%.2f", mb);
    EXPECT_NE(res.markdown.find(text), std::string::npos) << text;
    ++checked;
  }
  EXPECT_EQ(checked, 3);
}

// The same for a phase row: Table 1b's unseen row, bound included, from results.csv.
TEST(Report, PhaseRowCanBeRecomputedFromResultsCsv) {
  const fs::path dir = fresh_dir("recompute_phase");
  write_report(campaign(4), kDefaults, dir.string());
  const auto rows = simple_csv(slurp(dir / "results.csv"));
  std::map<std::string, size_t> col;
  for (size_t i = 0; i < rows[0].size(); ++i) col[rows[0][i]] = i;
  ASSERT_TRUE(col.count("accuracy:global@unseen"));
  ASSERT_TRUE(col.count("ceiling:global@unseen"));
  // (maps, arch) -> lr -> runs' (val, unseen accuracy %, unseen bound %)
  struct Run {
    double val, acc, bound;
  };
  std::map<std::pair<int, std::string>, std::map<double, std::vector<Run>>> runs;
  for (size_t i = 1; i < rows.size(); ++i) {
    const auto& r = rows[i];
    runs[{std::stoi(r[col.at("maps")]), r[col.at("arch")]}][std::stod(r[col.at("lr")])].push_back(
        {std::stod(r[col.at("val_accuracy")]), 100 * std::stod(r[col.at("accuracy:global@unseen")]),
         100 * std::stod(r[col.at("ceiling:global@unseen")])});
  }
  auto best = [&](int maps, const std::string& arch) {
    double best_mean = -1;
    std::vector<Run> pick;
    for (const auto& [lr, v] : runs.at({maps, arch})) {
      double m = 0;
      for (const auto& x : v) m += x.val / static_cast<double>(v.size());
      if (m > best_mean + 1e-12) {
        best_mean = m;
        pick = v;
      }
    }
    return pick;
  };
  const auto table = simple_csv(slurp(dir / "tables.csv"));
  std::map<std::string, size_t> tc;
  for (size_t i = 0; i < table[0].size(); ++i) tc[table[0][i]] = i;
  int checked = 0;
  for (size_t i = 1; i < table.size(); ++i) {
    const auto& t = table[i];
    if (t[tc.at("table")] != "phases" || t[tc.at("phase")] != "unseen") continue;
    EXPECT_EQ(t[tc.at("condition")], "global");
    const int maps = std::stoi(t[tc.at("maps")]);
    const std::vector<Run> bel = best(maps, "bel"), nobel = best(maps, "nobel");
    std::vector<double> ab, an;
    double mb = 0, mn = 0, bound = 0;
    for (const Run& x : bel) {
      ab.push_back(x.acc);
      mb += x.acc / static_cast<double>(bel.size());
      bound += x.bound / static_cast<double>(bel.size() + nobel.size());
    }
    for (const Run& x : nobel) {
      an.push_back(x.acc);
      mn += x.acc / static_cast<double>(nobel.size());
      bound += x.bound / static_cast<double>(bel.size() + nobel.size());
    }
    EXPECT_NEAR(std::stod(t[tc.at("bel_mean")]), mb, 1e-9);
    EXPECT_NEAR(std::stod(t[tc.at("nobel_mean")]), mn, 1e-9);
    EXPECT_NEAR(std::stod(t[tc.at("diff")]), mb - mn, 1e-9);
    EXPECT_NEAR(std::stod(t[tc.at("p")]), *welch_t_test(ab, an).p, 1e-12);
    EXPECT_NEAR(std::stod(t[tc.at("ceiling")]), bound, 1e-9);
    EXPECT_EQ(t[tc.at("told_bound")], "");  // no told bound per phase in these runs
    ++checked;
  }
  EXPECT_EQ(checked, 3);
}

TEST(Report, AWorldSweepAloneGivesTheWorldTableAndNoRunTables) {
  const fs::path dir = fresh_dir("world_only");
  std::vector<BoundRecord> bounds;
  for (int set = 0; set < 3; ++set)
    for (const char* point : {"{}", "{\"detection\":0.8}"}) {
      BoundRecord b;
      b.job_id = std::string("b") + std::to_string(set) + point;
      b.point = nlohmann::json::parse(point);
      b.map_set = set;
      b.bound["global"] = 0.5 + 0.01 * set;
      b.bound_history["global"] = 0.6;
      b.samples["global"] = 1000 + set;
      bounds.push_back(b);
    }
  std::ostringstream out;
  run_report({}, bounds, dir.string(), kDefaults, out);
  EXPECT_TRUE(fs::exists(dir / "world.csv"));
  EXPECT_TRUE(fs::exists(dir / "index.html"));
  EXPECT_FALSE(fs::exists(dir / "results.csv"));
  EXPECT_NE(out.str().find("| defaults "), std::string::npos) << out.str();
  EXPECT_NE(out.str().find("| detection=0.8 "), std::string::npos);
  EXPECT_NE(out.str().find("51.00 ± 1.00"), std::string::npos);
  EXPECT_NE(slurp(dir / "index.html").find("id=\"table-world\""), std::string::npos);
  EXPECT_THROW(write_report({}, {}, kDefaults, dir.string()), tom::InputError);
}

TEST(Report, ExtraAxesGiveNumberedPlotsAndLabelledSections) {
  const fs::path dir = fresh_dir("two_sets");
  const ReportResult res = write_report(campaign(4, true), kDefaults, dir.string());
  EXPECT_TRUE(fs::is_regular_file(dir / "accuracy_global-1.svg"));
  EXPECT_TRUE(fs::is_regular_file(dir / "gain_aligned-2.svg"));
  EXPECT_NE(res.markdown.find("## Results for min_history=3"), std::string::npos);
  EXPECT_NE(slurp(dir / "index.html").find("Figures for min_history=0"), std::string::npos);
}

TEST(Report, NamedRunsGiveTheLearningCurvesAndUnknownOnesAreRefused) {
  const auto recs = campaign(5);
  ReportOptions opt;
  opt.curve_jobs = {recs[3].job_id, recs[40].job_id};
  const fs::path dir = fresh_dir("curves");
  write_report(recs, opt, dir.string());
  const std::string svg = slurp(dir / "learning_curves.svg");
  EXPECT_NE(svg.find(recs[3].arch + " lr " + format_double(recs[3].lr) + " seed " +
                     std::to_string(recs[3].seed)),
            std::string::npos);
  opt.curve_jobs = {"no-such-job"};
  EXPECT_THROW(write_report(recs, opt, dir.string()), tom::InputError);
}

TEST(Report, RunReportPrintsTheTablesAndWhereTheReportIs) {
  const fs::path dir = fresh_dir("run_report");
  std::ostringstream out;
  EXPECT_EQ(run_report(campaign(6), dir.string(), kDefaults, out), 0);
  EXPECT_NE(out.str().find("### Table 1. Global target accuracy (%)"), std::string::npos);
  EXPECT_NE(out.str().find("Report: " + (dir / "index.html").string()), std::string::npos);
  EXPECT_THROW(run_report({}, dir.string(), kDefaults, out), tom::InputError);
  // A file where the folder should go is bad input, not a crash.
  EXPECT_THROW(run_report(campaign(6), (dir / "tables.md").string(), kDefaults, out),
               tom::InputError);
}

// The real trainer descriptors of campaigns/quick.toml (coordinator/campaign/jobs.h) become
// records whose only split is by map count, and the report covers every trainer job.
TEST(Report, QuickCampaignDescriptorsGiveOneTableSetPerCampaign) {
  const Campaign c = load_campaign(std::string(TOM_SOURCE_DIR) + "/campaigns/quick.toml");
  tom::sim::Rng rng(12);
  std::vector<RunRecord> recs;
  std::set<int> maps;
  for (const Job& j : expand_jobs(c)) {
    if (j.kind != JobKind::kTrain) continue;
    const double acc = 0.3 + 0.1 * rng.uniform();
    const nlohmann::json train_run = {{"epochs_run", 2},
                                      {"best_epoch", 2},
                                      {"best_val_target_accuracy", acc},
                                      {"history",
                                       {{{"epoch", 1}, {"val_target_accuracy", acc / 2}},
                                        {{"epoch", 2}, {"val_target_accuracy", acc}}}}};
    const nlohmann::json metrics = {
        {"conditions",
         {{"global", {{"target_accuracy", acc}, {"samples", 300u}, {"skipped", 0u}}},
          {"hidden", {{"target_accuracy", acc - 0.05}, {"samples", 40u}, {"skipped", 2u}}}}},
        {"next_action_accuracy", 0.25},
        {"next_position_accuracy", 0.3},
        {"belief_kl", nullptr}};
    recs.push_back(record_from_json(j.id, j.descriptor, train_run, metrics));
    maps.insert(recs.back().maps);
    EXPECT_EQ(recs.back().params.count("train_dataset"), 1u);
  }
  ASSERT_FALSE(recs.empty());
  const auto sets = build_tables(recs);
  ASSERT_EQ(sets.size(), 1u);
  EXPECT_EQ(sets[0].runs.size(), recs.size());
  EXPECT_EQ(map_counts(sets[0]), std::vector<int>(maps.begin(), maps.end()));
  ASSERT_EQ(sets[0].tables.size(), 2u);  // global and hidden
  EXPECT_EQ(sets[0].tables[0].rows.size(), maps.size());
  const fs::path dir = fresh_dir("quick_descriptors");
  write_report(recs, kDefaults, dir.string());
  EXPECT_EQ(read_results_csv((dir / "results.csv").string()).size(), recs.size());
}

// --- headless browser ---------------------------------------------------------------

// Decodes an 8-bit RGB/RGBA non-interlaced PNG (what Chromium writes) with zlib loaded at
// run time, and returns the share of pixels that differ from the top-left one; -1 on
// a decoding problem (with `why` set).
double share_off_background(const std::string& png, std::string& why) {
  auto be32 = [&](size_t at) {
    return (static_cast<uint32_t>(static_cast<unsigned char>(png[at])) << 24) |
           (static_cast<uint32_t>(static_cast<unsigned char>(png[at + 1])) << 16) |
           (static_cast<uint32_t>(static_cast<unsigned char>(png[at + 2])) << 8) |
           static_cast<uint32_t>(static_cast<unsigned char>(png[at + 3]));
  };
  if (png.size() < 33 || png.compare(1, 3, "PNG") != 0) return why = "not a PNG", -1;
  const uint32_t w = be32(16), h = be32(20);
  const int depth = png[24], type = png[25], interlace = png[28];
  const int bpp = type == 6 ? 4 : type == 2 ? 3 : 0;
  if (depth != 8 || bpp == 0 || interlace != 0) return why = "unexpected PNG format", -1;
  std::string idat;
  for (size_t at = 8; at + 8 <= png.size();) {
    const uint32_t len = be32(at);
    if (png.compare(at + 4, 4, "IDAT") == 0) idat += png.substr(at + 8, len);
    at += 12 + len;
  }
  void* lib = dlopen("libz.so.1", RTLD_NOW);
  if (!lib) return why = "libz.so.1 not found", -1;
  using Uncompress = int (*)(Bytef*, uLongf*, const Bytef*, uLong);
  auto uncompress_fn = reinterpret_cast<Uncompress>(dlsym(lib, "uncompress"));
  const size_t stride = static_cast<size_t>(w) * bpp;
  std::vector<unsigned char> raw((stride + 1) * h);
  uLongf raw_len = raw.size();
  const int rc = uncompress_fn
                     ? uncompress_fn(raw.data(), &raw_len,
                                     reinterpret_cast<const Bytef*>(idat.data()), idat.size())
                     : -1;
  dlclose(lib);
  if (rc != Z_OK || raw_len != raw.size()) return why = "inflate failed", -1;
  std::vector<unsigned char> img(stride * h), prev(stride, 0);
  for (uint32_t y = 0; y < h; ++y) {
    const unsigned char filter = raw[y * (stride + 1)];
    const unsigned char* in = &raw[y * (stride + 1) + 1];
    unsigned char* row = &img[y * stride];
    for (size_t x = 0; x < stride; ++x) {
      const int a = x >= static_cast<size_t>(bpp) ? row[x - bpp] : 0;
      const int b = prev[x];
      const int c = x >= static_cast<size_t>(bpp) ? prev[x - bpp] : 0;
      int pred = 0;
      switch (filter) {
        case 0:
          pred = 0;
          break;
        case 1:
          pred = a;
          break;
        case 2:
          pred = b;
          break;
        case 3:
          pred = (a + b) / 2;
          break;
        case 4: {
          const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
          pred = pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
          break;
        }
        default:
          return why = "bad PNG filter", -1;
      }
      row[x] = static_cast<unsigned char>(in[x] + pred);
    }
    std::copy(row, row + stride, prev.begin());
  }
  size_t off = 0;
  for (size_t i = 0; i < static_cast<size_t>(w) * h; ++i)
    if (!std::equal(img.begin() + i * bpp, img.begin() + (i + 1) * bpp, img.begin())) ++off;
  return static_cast<double>(off) / (static_cast<double>(w) * h);
}

TEST(Report, IndexHtmlRendersInHeadlessChromium) {
  if (!fs::exists("/usr/bin/chromium"))
    GTEST_SKIP() << "/usr/bin/chromium is not installed (Debian package chromium): the "
                    "browser rendering check is skipped";
  const fs::path dir = fs::absolute(fresh_dir("chromium"));
  const auto recs = campaign(7);
  write_report(recs, kDefaults, dir.string());
  const auto sets = build_tables(recs);
  const Cell& cell = sets[0].tables[0].rows[1].cell;  // Table 1, 25 maps
  const std::string url = "file://" + (dir / "index.html").string();

  // One browser over the DevTools pipe, every wait a condition with a real
  // deadline (tests/headless_chromium.h says why not Chromium's command line).
  const std::string log = (dir / "chromium.log").string();
  e2e::HeadlessChromium page(url, log, 1200, 1600);
  ASSERT_TRUE(page.ok()) << page.error() << "\n" << slurp(log);
  std::string dom;
  ASSERT_TRUE(page.wait_for_dom(
      60, [](const std::string& d) { return d.find("Table 5. Different test agents") != d.npos; },
      &dom))
      << page.error() << "\n"
      << dom;
  EXPECT_NE(dom.find("Table 1. Global target accuracy (%)"), std::string::npos);
  EXPECT_NE(dom.find("<td>" + format_percent(cell.bel.mean) + "</td>"), std::string::npos);
  std::string p_text = format_p(cell.test) + (cell.significant ? " *" : "");
  if (p_text[0] == '<') p_text = "&lt;" + p_text.substr(1);  // as the DOM serialises it
  EXPECT_NE(dom.find("<td>" + p_text + "</td>"), std::string::npos) << p_text;
  EXPECT_NE(dom.find("<svg"), std::string::npos);
  EXPECT_TRUE(page.page_errors().empty()) << page.page_errors().front();

  const fs::path shot = dir / "screenshot.png";
  ASSERT_TRUE(page.screenshot(shot.string())) << page.error() << "\n" << slurp(log);
  const std::string png = slurp(shot);
  ASSERT_GT(png.size(), 1000u);
  std::string why;
  const double share = share_off_background(png, why);
  ASSERT_GE(share, 0.0) << why;
  // Text, table rules and plot lines: far more than a blank page, far less than a flood.
  EXPECT_GT(share, 0.02);
  EXPECT_LT(share, 0.9);
}

}  // namespace
}  // namespace tom::coord
