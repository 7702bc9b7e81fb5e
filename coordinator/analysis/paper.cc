#include "coordinator/analysis/paper.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace tom::coord {

double PaperRow::highest() const {
  double h = std::max(bel25, nobel25);
  if (bel5) h = std::max(h, *bel5);
  if (nobel5) h = std::max(h, *nobel5);
  return h;
}

const std::vector<PaperRow>& paper_rows() {
  // Facts from the paper's tables (reported-numbers.md), BEL and NoBEL.
  static const std::vector<PaperRow> rows = {
      {"global", "global", 69.45, 67.57, 59.26, 61.51},
      {"hidden", "hidden", 57.11, 51.56, 37.44, 38.56},
      {"neglected-3, visible", "neglected-3-seen", 99, 99, {}, {}},
      {"neglected-2, visible", "neglected-2-seen", 98.89, 98.44, {}, {}},
      {"neglected-1, visible", "neglected-1-seen", 97.72, 96.67, {}, {}},
      {"neglected-3, not visible", "neglected-3-unseen", 98.56, 97.33, {}, {}},
      {"neglected-2, not visible", "neglected-2-unseen", 94.17, 91.78, {}, {}},
      {"neglected-1, not visible", "neglected-1-unseen", 85.28, 81.89, {}, {}},
      {"aligned-3, visible", "aligned-3-seen", 43.50, 36.22, {}, {}},
      {"aligned-2, visible", "aligned-2-seen", 40.94, 31.61, {}, {}},
      {"aligned-1, visible", "aligned-1-seen", 51.44, 45.78, {}, {}},
      {"aligned-3, not visible", "aligned-3-unseen", 16.61, 11.56, {}, {}},
      {"aligned-2, not visible", "aligned-2-unseen", 17.56, 10.83, {}, {}},
      {"aligned-1, not visible", "aligned-1-unseen", 42.56, 34.83, {}, {}},
  };
  return rows;
}

ReadingVerdict judge_reading(const WorldRow& row) {
  ReadingVerdict v;
  for (const PaperRow& p : paper_rows()) {
    auto it = row.ceiling.find(p.condition);
    if (it == row.ceiling.end() || it->second.n == 0) {
      v.missing.push_back(p.name);
      continue;
    }
    if (p.highest() > it->second.mean + kPossibleMargin) v.refuted_by.push_back(p.name);
  }
  return v;
}

namespace {

std::string pct(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", v);
  return buf;
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const std::string& x : v) s += (s.empty() ? "" : "; ") + x;
  return s;
}

void table(std::ostringstream& out, const std::vector<std::vector<std::string>>& grid) {
  for (size_t r = 0; r < grid.size(); ++r) {
    out << "|";
    for (const std::string& c : grid[r]) out << " " << c << " |";
    out << "\n";
    if (r == 0) {
      out << "|";
      for (size_t i = 0; i < grid[0].size(); ++i) out << (i == 0 ? " --- |" : " ---: |");
      out << "\n";
    }
  }
  out << "\n";
}

std::string row_name(const WorldRow& r) {
  std::string s = r.label;
  if (r.window != 5) s += ", window=" + std::to_string(r.window);
  if (!r.include_final) s += ", no final step";
  if (r.distractors != "any-free" && r.point.find("distractors") == r.point.end())
    s += ", distractors=" + r.distractors;
  if (r.min_history != 0) s += ", min_history=" + std::to_string(r.min_history);
  return s;
}

}  // namespace

std::string render_readings_markdown(const std::vector<WorldRow>& rows) {
  if (rows.empty()) return "";
  std::ostringstream out;
  out << "## Readings: the paper's numbers against the ceiling\n\n";
  std::vector<std::vector<std::string>> a = {{"#", "reading", "unseen", "sighting", "later",
                                              "final", "mean steps", "samples / map set",
                                              "verdict"}};
  for (size_t i = 0; i < rows.size(); ++i) {
    const WorldRow& r = rows[i];
    std::vector<std::string> line = {std::to_string(i + 1), row_name(r)};
    double total = 0;
    for (const char* ph : {"unseen", "sighting", "later", "final"}) {
      auto it = r.phase_samples.find(ph);
      total += it == r.phase_samples.end() ? 0 : it->second;
    }
    for (const char* ph : {"unseen", "sighting", "later", "final"}) {
      auto it = r.phase_samples.find(ph);
      line.push_back(total > 0 && it != r.phase_samples.end() ? pct(100 * it->second / total) + "%"
                                                              : "n/a");
    }
    line.push_back(r.mean_steps > 0 ? pct(r.mean_steps) : "n/a");
    char s[32];
    std::snprintf(s, sizeof s, "%.0f", r.samples);
    line.push_back(s);
    const ReadingVerdict v = judge_reading(r);
    line.push_back(v.possible()           ? "**possible**"
                   : v.refuted_by.empty() ? "incomplete (no bound for: " + join(v.missing) + ")"
                                          : "refuted by " + join(v.refuted_by));
    a.push_back(std::move(line));
  }
  table(out, a);
  std::vector<std::vector<std::string>> b = {{"paper row", "paper (highest)"}};
  for (size_t i = 0; i < rows.size(); ++i) b[0].push_back("#" + std::to_string(i + 1));
  for (const PaperRow& p : paper_rows()) {
    std::vector<std::string> line = {p.name, pct(p.highest())};
    for (const WorldRow& r : rows) {
      auto it = r.ceiling.find(p.condition);
      if (it == r.ceiling.end() || it->second.n == 0) {
        line.push_back("n/a");
        continue;
      }
      const bool above = p.highest() > it->second.mean + kPossibleMargin;
      std::string text = pct(it->second.mean);
      if (it->second.sd) text += " ± " + pct(*it->second.sd);
      line.push_back(above ? "**" + text + "**" : text);
    }
    b.push_back(std::move(line));
  }
  table(out, b);
  out << "Ceiling: the observer that sees the whole history and is not told the phase "
         "(with a_t in the input: told it, generously; with distractors only on seen cells: the "
         "Bayes observer), mean ± s.d. over map sets. Bold: the paper's "
         "number lies more than "
      << pct(kPossibleMargin)
      << " points above it, which refutes the reading. Phase mix: shares of the global "
         "samples.\n\n";
  return out.str();
}

std::string render_paper_comparison(const TableSet& set, const TableOptions& opt) {
  const std::vector<int> maps = map_counts(set);
  std::vector<std::vector<std::string>> grid = {{"paper row", "maps", "paper BEL", "tomsweep BEL",
                                                 "diff", "paper NoBEL", "tomsweep NoBEL", "diff",
                                                 "ceiling", "seeds"}};
  auto summary = [](const Summary& s) {
    if (s.n == 0) return std::string("n/a");
    std::string t = pct(s.mean);
    if (s.variance) t += " ± " + pct(std::sqrt(*s.variance));
    return t;
  };
  auto diff = [](const Summary& s, double paper) {
    if (s.n == 0) return std::string("n/a");
    char b[32];
    std::snprintf(b, sizeof b, "%+.1f", s.mean - paper);
    return std::string(b);
  };
  for (int m : {5, 25}) {
    if (std::find(maps.begin(), maps.end(), m) == maps.end()) continue;
    for (const PaperRow& p : paper_rows()) {
      if (m == 5 && !p.bel5) continue;
      const Cell c = compare_condition(set, m, p.condition, opt);
      if (c.bel.n == 0 && c.nobel.n == 0) continue;
      const double pb = m == 5 ? *p.bel5 : p.bel25, pn = m == 5 ? *p.nobel5 : p.nobel25;
      grid.push_back({p.name, std::to_string(m), pct(pb), summary(c.bel), diff(c.bel, pb), pct(pn),
                      summary(c.nobel), diff(c.nobel, pn), c.bound ? pct(*c.bound) : "n/a",
                      std::to_string(c.bel.n) + "/" + std::to_string(c.nobel.n)});
    }
  }
  if (grid.size() == 1) return "";
  std::ostringstream out;
  out << "## The paper's rows" << (set.label.empty() ? "" : " (" + set.label + ")") << "\n\n";
  table(out, grid);
  out << "Paper: Bianco & Ognibene (ICRA 2023), the rows at 5 and 25 training maps; tomsweep: "
         "mean ± s.d. over seeds, each architecture at its best learning rate; diff: tomsweep "
         "minus paper; ceiling: the reachable bound on the same samples (no observer of the "
         "input does better).\n\n";
  return out.str();
}

}  // namespace tom::coord
