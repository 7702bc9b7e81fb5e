#include "coordinator/analysis/report.h"

#include "coordinator/analysis/paper.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <set>
#include <sstream>
#include <stdexcept>

#include "coordinator/analysis/plots.h"
#include "coordinator/analysis/tables.h"
#include "sim/base/error.h"
#include "sim/base/files.h"

namespace tom::coord {
namespace {

namespace fs = std::filesystem;

struct Figure {
  std::string file;
  std::string caption;
  std::string svg;
};

// The learning-curve runs: named ones, or the default choice (see report.h).
std::vector<RunRecord> curve_runs(const std::vector<RunRecord>& records,
                                  const std::vector<TableSet>& sets, const ReportOptions& options) {
  std::vector<RunRecord> out;
  if (!options.curve_jobs.empty()) {
    for (const auto& id : options.curve_jobs) {
      auto it = std::find_if(records.begin(), records.end(),
                             [&](const RunRecord& r) { return r.job_id == id; });
      if (it == records.end())
        throw tom::InputError("learning curve: no run has job id \"" + id + "\"");
      out.push_back(*it);
    }
    return out;
  }
  const TableSet& set = sets.front();
  const std::vector<int> maps = map_counts(set);
  if (maps.empty()) return out;  // every run of the set diverged: no curve to draw
  for (const char* arch : {"bel", "nobel"}) {
    const BestLr* best = find_best_lr(set, maps.back(), arch);
    if (!best) continue;
    const RunRecord* pick = nullptr;
    for (const auto& r : set.runs)
      if (r.maps == maps.back() && r.arch == arch && r.lr == best->lr &&
          (!pick || r.val_accuracy > pick->val_accuracy))
        pick = &r;
    if (pick) out.push_back(*pick);
  }
  return out;
}

bool set_has(const TableSet& set, const std::string& cond) {
  for (const auto& r : set.runs)
    if (r.accuracy.count(cond)) return true;
  return false;
}

std::vector<std::string> conditions_of(const TableSet& set, const std::string& prefix) {
  std::set<std::string, bool (*)(const std::string&, const std::string&)> s(&condition_less);
  for (const auto& r : set.runs)
    for (const auto& [c, v] : r.accuracy)
      if (c.rfind(prefix, 0) == 0 && c.find('@') == std::string::npos) s.insert(c);
  return std::vector<std::string>(s.begin(), s.end());
}

std::string lr_choice_html(const TableSet& set) {
  std::ostringstream o;
  o << "<table class=\"lr\">\n<thead><tr><th>Train maps</th><th>arch</th><th>chosen LR</th>"
       "<th>mean val. accuracy (%) by LR (runs)</th></tr></thead>\n<tbody>\n";
  for (const auto& b : set.best_lr) {
    o << "<tr><th scope=\"row\">" << b.maps << "</th><td>" << html_escape(b.arch) << "</td><td>"
      << format_double(b.lr) << "</td><td>";
    for (size_t i = 0; i < b.candidates.size(); ++i) {
      const auto& c = b.candidates[i];
      const bool chosen = c.lr == b.lr;
      o << (i ? "; " : "") << (chosen ? "<strong>" : "") << format_double(c.lr) << ": "
        << format_percent(100.0 * c.mean_val_accuracy) << " (" << c.runs << ")"
        << (chosen ? "</strong>" : "");
    }
    o << "</td></tr>\n";
  }
  o << "</tbody>\n</table>\n";
  return o.str();
}

const char* const kCss = R"(body{font-family:"DejaVu Sans",Arial,sans-serif;margin:24px auto;
max-width:1100px;color:#222;line-height:1.4;padding:0 16px}
h1{font-size:24px}h2{font-size:20px;border-bottom:1px solid #ccc;padding-bottom:4px;margin-top:32px}
h3{font-size:16px;margin-top:24px}
table{border-collapse:collapse;margin:8px 0;font-size:13px}
th,td{padding:3px 9px;border-top:1px solid #ddd;border-bottom:1px solid #ddd}
thead th{border-bottom:2px solid #444;background:#f4f4f4}
table.results td{text-align:right;font-variant-numeric:tabular-nums}
tr.sig td{font-weight:bold;background:#fff6d5}
p.note{font-size:12px;color:#555;margin:2px 0}p.omitted{color:#8a4b00}p.warning{color:#8a1c00;margin:6px 0}
figure{margin:16px 0}figcaption{font-size:12px;color:#555}
dl.meta{display:grid;grid-template-columns:max-content auto;gap:2px 12px;font-size:13px}
dl.meta dt{font-weight:bold}dl.meta dd{margin:0})";

// The figures of one table set (file names end in `suffix`); charts without
// points are left out.
std::vector<Figure> set_figures(const TableSet& set, const std::string& suffix,
                                const ReportOptions& options) {
  std::vector<Figure> out;
  auto add = [&](const std::string& stem, const std::string& caption, const LineChart& c) {
    bool any = false;
    for (const auto& s : c.series) any |= !s.points.empty();
    if (any) out.push_back({stem + suffix + ".svg", caption, render_svg(c)});
  };
  for (const char* cond : {"global", "hidden"})
    if (set_has(set, cond))
      add(std::string("accuracy_") + cond,
          std::string("Target accuracy vs train maps, ") + cond +
              " condition (mean ± 1 s.d. over seeds).",
          accuracy_chart(set, cond, options.tables));
  std::vector<std::string> main = {"global", "hidden"};
  for (const auto& a : conditions_of(set, "agent-")) main.push_back(a);
  add("gain_main", "Gain bel − nobel vs train maps: global, hidden and test-agent conditions.",
      gain_chart(set, main, "Gain bel - nobel", options.tables));
  add("gain_neglected", "Gain bel − nobel vs train maps, neglected-distractor conditions.",
      gain_chart(set, conditions_of(set, "neglected-"), "Gain bel - nobel, neglected",
                 options.tables));
  add("gain_aligned", "Gain bel − nobel vs train maps, aligned-distractor conditions.",
      gain_chart(set, conditions_of(set, "aligned-"), "Gain bel - nobel, aligned", options.tables));
  return out;
}

// The learning-curve figure; its file is empty when no run has a curve.
Figure curve_figure(const std::vector<RunRecord>& records, const std::vector<TableSet>& sets,
                    const ReportOptions& options) {
  const std::vector<RunRecord> curves =
      records.empty() ? std::vector<RunRecord>{} : curve_runs(records, sets, options);
  bool any_curve = false;
  for (const auto& r : curves) any_curve |= !r.val_curve.empty();
  if (!any_curve || curves.empty()) return {};
  std::string title = "Learning curves";
  if (options.curve_jobs.empty()) title += ", " + std::to_string(curves.front().maps) + " maps";
  return {"learning_curves.svg",
          "Validation target accuracy per epoch" +
              std::string(options.curve_jobs.empty()
                              ? " of the best run of each architecture at the largest map count."
                              : " of the chosen runs."),
          render_svg(learning_curve_chart(curves, title))};
}

std::string figure_html(const Figure& f) {
  return "<figure>\n" + f.svg + "<figcaption>" + html_escape(f.caption) + " (<a href=\"" + f.file +
         "\">" + f.file + "</a>)</figcaption>\n</figure>\n";
}

// The head of index.html: title, style and what the runs cover.
std::string html_head(const std::vector<RunRecord>& records, size_t bounds, size_t world_points,
                      const ReportOptions& options) {
  std::set<std::string> archs, seeds;
  std::set<int> maps;
  std::map<std::string, std::set<std::string>> params;
  for (const auto& r : records) {
    archs.insert(r.arch);
    seeds.insert(std::to_string(r.seed));
    maps.insert(r.maps);
    for (const auto& [k, v] : r.params) params[k].insert(v);
  }
  auto join = [](const auto& items) {
    std::string s;
    for (const auto& x : items) {
      std::ostringstream o;
      o << x;
      s += (s.empty() ? "" : ", ") + o.str();
    }
    return s;
  };
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>"
    << html_escape(options.title) << "</title>\n<style>\n"
    << kCss << "\n</style>\n</head>\n<body>\n";
  h << "<h1>" << html_escape(options.title) << "</h1>\n<dl class=\"meta\">\n";
  h << "<dt>training runs</dt><dd>" << records.size() << "</dd>\n";
  if (bounds > 0)
    h << "<dt>bound results</dt><dd>" << bounds << " (" << world_points << " world points)</dd>\n";
  h << "<dt>architectures</dt><dd>" << html_escape(join(archs)) << "</dd>\n";
  h << "<dt>train maps</dt><dd>" << join(maps) << "</dd>\n";
  h << "<dt>seeds</dt><dd>" << seeds.size() << "</dd>\n";
  for (const auto& [k, v] : params)
    if (k != "arch" && k != "maps" && !options.tables.ignore_params.count(k))
      h << "<dt>" << html_escape(k) << "</dt><dd>" << html_escape(join(v)) << "</dd>\n";
  h << "<dt>test</dt><dd>" << (options.tables.paired ? "paired t-test by seed" : "Welch's t-test")
    << ", two-sided, "
    << "marked when p &lt; " << options.tables.alpha << "</dd>\n</dl>\n";
  return h.str();
}

// The warning above the tables when runs that the tables pool ran under
// different settings: `mixed` is coord::mixed_settings of the records, and
// an empty list gives "". One wording for tables.md and index.html.
const char* const kMixedTitle = "Warning: runs at the same grid point ran under different settings";
const char* const kMixedWhy =
    " (a default changed between the builds that ran them, or workers of different builds "
    "served the campaign); the tables pool them:";

std::string mixed_settings_markdown(const std::vector<std::string>& mixed) {
  if (mixed.empty()) return "";
  std::string md = std::string("**") + kMixedTitle + "**" + kMixedWhy + "\n\n";
  for (const auto& m : mixed) md += "- " + m + "\n";
  return md + "\n";
}

std::string mixed_settings_html(const std::vector<std::string>& mixed) {
  if (mixed.empty()) return "";
  std::string h = std::string("<p class=\"warning\"><strong>") + kMixedTitle + "</strong>" +
                  html_escape(kMixedWhy) + "</p>\n<ul>\n";
  for (const auto& m : mixed) h += "<li>" + html_escape(m) + "</li>\n";
  return h + "</ul>\n";
}

// index.html: everything inline, so the one file reads offline on its own.
std::string index_html(const std::vector<RunRecord>& records, size_t bounds,
                       const std::vector<WorldRow>& world, const std::vector<TableSet>& sets,
                       const std::vector<std::vector<Figure>>& figures, const Figure& curve_fig,
                       const std::vector<std::string>& mixed, const ReportOptions& options) {
  std::ostringstream h;
  h << html_head(records, bounds, world.size(), options);
  h << mixed_settings_html(mixed);
  if (!records.empty())
    h << "<p>Files: <a href=\"tables.md\">tables.md</a>, <a href=\"tables.tex\">tables.tex</a>, "
         "<a href=\"tables.csv\">tables.csv</a>, <a href=\"results.csv\">results.csv</a> "
         "(one row per training run: every number in the tables comes from it)"
      << (world.empty() ? "" : ", <a href=\"world.csv\">world.csv</a>") << ".</p>\n";
  else
    h << "<p>Files: <a href=\"tables.md\">tables.md</a>, <a href=\"world.csv\">world.csv</a> "
         "(every bound of every world point).</p>\n";
  h << render_html_tables(sets, options.tables);
  h << render_world_html(world);
  for (size_t i = 0; i < sets.size(); ++i) {
    h << "<h2>Figures" << (sets[i].label.empty() ? "" : " for " + html_escape(sets[i].label))
      << "</h2>\n";
    for (const auto& f : figures[i]) h << figure_html(f);
    h << "<h3>Learning-rate choice"
      << (sets[i].label.empty() ? "" : ", " + html_escape(sets[i].label))
      << "</h3>\n<p class=\"note\">Per (train maps, arch), the rate with the highest mean "
         "validation accuracy over seeds; every table row at that map count uses it.</p>\n"
      << lr_choice_html(sets[i]);
  }
  if (!curve_fig.file.empty()) h << "<h2>Learning curves</h2>\n" << figure_html(curve_fig);
  h << "</body>\n</html>\n";
  return h.str();
}

}  // namespace

namespace {
// The readings table, for world sweeps that bound every condition the paper
// reports (a sweep of a few conditions says nothing about the others).
std::string readings_markdown(const std::vector<WorldRow>& world) {
  for (const WorldRow& r : world)
    if (judge_reading(r).missing.empty()) return render_readings_markdown(world);
  return "";
}
}  // namespace

ReportResult write_report(const std::vector<RunRecord>& records, const ReportOptions& options,
                          const std::string& out_dir) {
  return write_report(records, {}, options, out_dir);
}

ReportResult write_report(const std::vector<RunRecord>& records,
                          const std::vector<BoundRecord>& bounds, const ReportOptions& options,
                          const std::string& out_dir) {
  if (records.empty() && bounds.empty())
    throw tom::InputError("no training runs and no bound results to report");
  const std::vector<WorldRow> world = build_world_table(bounds);
  const std::vector<TableSet> sets =
      records.empty() ? std::vector<TableSet>{} : build_tables(records, options.tables);
  const fs::path dir(out_dir);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir))
    throw tom::InputError("--out " + out_dir + ": cannot create the report folder" +
                          (ec ? ": " + ec.message() : ""));
  ReportResult res;
  auto emit = [&](const std::string& name, const std::string& text) {
    write_file_atomically((dir / name).string(), text);
    res.files.push_back(name);
  };
  if (!records.empty()) {
    std::ostringstream o;
    write_results_csv(records, o);
    emit("results.csv", o.str());
  }
  const std::vector<std::string> mixed = mixed_settings(records);
  std::string paper;
  for (const TableSet& set : sets) paper += render_paper_comparison(set, options.tables);
  res.markdown = mixed_settings_markdown(mixed) + render_markdown(sets, options.tables) + paper +
                 render_world_markdown(world) + readings_markdown(world) +
                 options.extra_markdown;
  emit("tables.md", res.markdown);
  for (const auto& [name, text] : options.extra_files) emit(name, text);
  if (!world.empty()) emit("world.csv", render_world_csv(world));
  if (!records.empty()) {
    emit("tables.csv", render_tables_csv(sets));
    emit("tables.tex", render_latex(sets, options.tables));
  }
  std::vector<std::vector<Figure>> figures;
  for (size_t i = 0; i < sets.size(); ++i)
    figures.push_back(
        set_figures(sets[i], sets.size() > 1 ? "-" + std::to_string(i + 1) : "", options));
  const Figure curve_fig = curve_figure(records, sets, options);
  for (const auto& fl : figures)
    for (const auto& f : fl) emit(f.file, f.svg);
  if (!curve_fig.file.empty()) emit(curve_fig.file, curve_fig.svg);
  emit("index.html",
       index_html(records, bounds.size(), world, sets, figures, curve_fig, mixed, options));
  return res;
}

int run_report(const std::vector<RunRecord>& records, const std::string& out_dir,
               const ReportOptions& options, std::ostream& out) {
  return run_report(records, {}, out_dir, options, out);
}

int run_report(const std::vector<RunRecord>& records, const std::vector<BoundRecord>& bounds,
               const std::string& out_dir, const ReportOptions& options, std::ostream& out) {
  const ReportResult res = write_report(records, bounds, options, out_dir);
  out << res.markdown;
  out << "Report: " << (fs::path(out_dir) / "index.html").string() << " (" << res.files.size()
      << " files)\n";
  return 0;
}

int run_report(const std::vector<RunRecord>& records, const std::string& out_dir,
               const ReportOptions& options) {
  return run_report(records, out_dir, options, std::cout);
}

}  // namespace tom::coord
