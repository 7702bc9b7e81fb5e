#include "coordinator/analysis/plots.h"

#include <cctype>
#include <cmath>
#include <regex>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "sim/base/rng.h"

namespace tom::coord {
namespace {

// Minimal XML well-formedness check: balanced, properly nested tags, quoted attribute
// values, known entities only, exactly one root. Returns "" or what is wrong.
std::string xml_problem(const std::string& s) {
  std::vector<std::string> stack;
  int roots = 0;
  size_t i = 0;
  while (i < s.size()) {
    if (s[i] == '&') {
      const size_t semi = s.find(';', i);
      if (semi == std::string::npos) return "bare & at " + std::to_string(i);
      const std::string ent = s.substr(i, semi - i + 1);
      if (ent != "&amp;" && ent != "&lt;" && ent != "&gt;" && ent != "&quot;" && ent != "&apos;" &&
          ent.rfind("&#", 0) != 0)
        return "unknown entity " + ent;
      i = semi + 1;
      continue;
    }
    if (s[i] != '<') {
      if (s[i] == '>') return "bare > at " + std::to_string(i);
      if (stack.empty() && !std::isspace(static_cast<unsigned char>(s[i])))
        return "text outside the root at " + std::to_string(i);
      ++i;
      continue;
    }
    const size_t close = s.find('>', i);
    if (close == std::string::npos) return "unclosed tag at " + std::to_string(i);
    std::string tag = s.substr(i + 1, close - i - 1);
    i = close + 1;
    if (tag.empty()) return "empty tag";
    if (tag[0] == '?' || tag[0] == '!') continue;
    if (tag[0] == '/') {
      if (stack.empty() || stack.back() != tag.substr(1))
        return "mismatched </" + tag.substr(1) + ">";
      stack.pop_back();
      continue;
    }
    const bool self = tag.back() == '/';
    if (self) tag.pop_back();
    size_t p = 0;
    while (p < tag.size() && !std::isspace(static_cast<unsigned char>(tag[p]))) ++p;
    const std::string name = tag.substr(0, p);
    // Attributes: name="value" pairs.
    while (p < tag.size()) {
      while (p < tag.size() && std::isspace(static_cast<unsigned char>(tag[p]))) ++p;
      if (p >= tag.size()) break;
      const size_t eq = tag.find('=', p);
      if (eq == std::string::npos || eq + 1 >= tag.size() || tag[eq + 1] != '"')
        return "unquoted attribute in <" + name + ">";
      const size_t end = tag.find('"', eq + 2);
      if (end == std::string::npos) return "unterminated attribute in <" + name + ">";
      if (tag.substr(eq + 2, end - eq - 2).find('<') != std::string::npos)
        return "< inside an attribute of <" + name + ">";
      p = end + 1;
    }
    if (stack.empty()) ++roots;
    if (!self) stack.push_back(name);
  }
  if (!stack.empty()) return "unclosed <" + stack.back() + ">";
  if (roots != 1) return std::to_string(roots) + " root elements";
  return "";
}

RunRecord run(const std::string& arch, int maps, double lr, int seed, double acc) {
  RunRecord r;
  r.job_id =
      arch + "-" + std::to_string(maps) + "-" + format_double(lr) + "-" + std::to_string(seed);
  r.arch = arch;
  r.maps = maps;
  r.lr = lr;
  r.seed = seed;
  r.val_accuracy = acc;
  r.accuracy["global"] = acc;
  r.accuracy["hidden"] = acc - 0.05;
  return r;
}

std::vector<RunRecord> campaign(uint64_t seed) {
  tom::sim::Rng rng(seed);
  std::vector<RunRecord> out;
  for (int maps : {5, 25, 120})
    for (int s = 1; s <= 4; ++s) {
      const double base = 0.30 + 0.04 * std::log10(maps);
      out.push_back(run("bel", maps, 0.0005, s, base + 0.03 + 0.02 * rng.uniform()));
      out.push_back(run("nobel", maps, 0.0005, s, base + 0.02 * rng.uniform()));
    }
  return out;
}

TEST(Plots, AccuracyChartHasBothArchitecturesWithOneSdBands) {
  const auto sets = build_tables(campaign(1));
  const LineChart c = accuracy_chart(sets[0], "global");
  EXPECT_TRUE(c.log_x);  // 5 .. 120 maps
  EXPECT_EQ(c.x_ticks, (std::vector<double>{5, 25, 120}));
  ASSERT_EQ(c.series.size(), 2u);
  EXPECT_EQ(c.series[0].name, "bel");
  EXPECT_EQ(c.series[1].name, "nobel");
  ASSERT_EQ(c.series[0].points.size(), 3u);
  const Cell cell = compare_condition(sets[0], 25, "global");
  const PlotPoint& p = c.series[0].points[1];
  EXPECT_EQ(p.x, 25);
  EXPECT_DOUBLE_EQ(p.y, cell.bel.mean);
  EXPECT_NEAR(*p.hi - p.y, std::sqrt(*cell.bel.variance), 1e-9);
  EXPECT_NEAR(p.y - *p.lo, std::sqrt(*cell.bel.variance), 1e-9);
}

TEST(Plots, GainChartFillsTheMarkersOfSignificantGains) {
  const auto sets = build_tables(campaign(2));
  const LineChart c = gain_chart(sets[0], {"global", "hidden", "neglected-1-seen"}, "Gain");
  ASSERT_EQ(c.series.size(), 2u);  // no neglected data: that line is left out
  ASSERT_TRUE(c.y_ref.has_value());
  for (const auto& s : c.series)
    for (const auto& pt : s.points) {
      const Cell cell = compare_condition(sets[0], static_cast<int>(pt.x), s.name);
      EXPECT_DOUBLE_EQ(pt.y, *cell.diff);
      EXPECT_EQ(pt.filled, cell.significant);
    }
}

TEST(Plots, SvgIsWellFormedAndLabelled) {
  const auto sets = build_tables(campaign(3));
  const std::string svg = render_svg(accuracy_chart(sets[0], "global"));
  EXPECT_EQ(xml_problem(svg), "");
  EXPECT_EQ(svg.rfind("<svg xmlns=\"http://www.w3.org/2000/svg\"", 0), 0u);
  EXPECT_NE(svg.find(">train maps</text>"), std::string::npos);
  EXPECT_NE(svg.find(">target accuracy (%)</text>"), std::string::npos);
  EXPECT_NE(svg.find(">120</text>"), std::string::npos);    // a map-count tick
  EXPECT_NE(svg.find("<polygon"), std::string::npos);       // the s.d. bands
  EXPECT_NE(svg.find(">nobel</text>"), std::string::npos);  // legend
  EXPECT_EQ(svg.find("nan"), std::string::npos);
  EXPECT_EQ(svg, render_svg(accuracy_chart(sets[0], "global")));  // deterministic
}

TEST(Plots, TextIsEscaped) {
  LineChart c;
  c.title = "a < b & \"c\"";
  c.series.push_back({"x<y", "#000000", false, true, {{1, 2, {}, {}, true}}});
  const std::string svg = render_svg(c);
  EXPECT_EQ(xml_problem(svg), "");
  EXPECT_NE(svg.find("a &lt; b &amp; &quot;c&quot;"), std::string::npos);
  EXPECT_NE(svg.find(">x&lt;y</text>"), std::string::npos);
}

TEST(Plots, EmptyAndSinglePointChartsStillRender) {
  LineChart empty;
  empty.title = "nothing";
  const std::string e = render_svg(empty);
  EXPECT_EQ(xml_problem(e), "");
  EXPECT_NE(e.find(">no data</text>"), std::string::npos);
  LineChart one;
  one.log_x = true;
  one.series.push_back({"only", "#123456", false, false, {{25, 40, 38, 42, true}}});
  const std::string o = render_svg(one);
  EXPECT_EQ(xml_problem(o), "");
  EXPECT_NE(o.find("<circle"), std::string::npos);  // a lone point gets a marker
  EXPECT_EQ(o.find("nan"), std::string::npos);
}

TEST(Plots, LearningCurveChartPlotsEveryEpochInPercent) {
  RunRecord r = run("bel", 25, 0.0005, 3, 0.4);
  r.val_curve = {0.25, 0.31, 0.38, 0.40};
  RunRecord q = run("nobel", 25, 0.001, 3, 0.4);
  q.val_curve = {0.24, 0.30};
  const LineChart c = learning_curve_chart({r, q}, "curves");
  ASSERT_EQ(c.series.size(), 2u);
  EXPECT_EQ(c.series[0].name, "bel lr 0.0005 seed 3");
  EXPECT_TRUE(c.series[1].dashed);
  ASSERT_EQ(c.series[0].points.size(), 4u);
  EXPECT_EQ(c.series[0].points[3].x, 4);
  EXPECT_DOUBLE_EQ(c.series[0].points[3].y, 40.0);
  const std::string svg = render_svg(c);
  EXPECT_EQ(xml_problem(svg), "");
  EXPECT_NE(svg.find(">epoch</text>"), std::string::npos);
}

// The x axis's tick labels of `svg` (the numbers under the plot), in order,
// with their x positions.
std::vector<std::pair<double, std::string>> x_labels(const std::string& svg) {
  std::vector<std::pair<double, std::string>> out;
  const std::regex label(
      "<text x=\"([0-9.]+)\" y=\"404.00\" text-anchor=\"middle\">([^<]*)</text>");
  for (auto it = std::sregex_iterator(svg.begin(), svg.end(), label); it != std::sregex_iterator();
       ++it)
    out.emplace_back(std::stod((*it)[1]), (*it)[2]);
  return out;
}

// Long runs (700, 5000 epochs) and short ones alike: a bounded number of
// whole-epoch labels, none touching its neighbour.
TEST(Plots, LearningCurveEpochLabelsAreWholeFewAndApartAtAnyRunLength) {
  for (int epochs : {2, 7, 40, 700, 5000, 123456}) {
    SCOPED_TRACE(std::to_string(epochs) + " epochs");
    RunRecord r = run("bel", 25, 0.0005, 3, 0.4);
    r.val_curve.assign(static_cast<size_t>(epochs), 0.3);
    for (size_t e = 0; e < r.val_curve.size(); ++e) r.val_curve[e] += 1e-5 * static_cast<double>(e);
    const auto labels = x_labels(render_svg(learning_curve_chart({r}, "curves")));
    ASSERT_GE(labels.size(), 2u);
    EXPECT_LE(labels.size(), 9u);
    for (size_t i = 0; i < labels.size(); ++i) {
      const std::string& t = labels[i].second;
      EXPECT_EQ(t.find_first_not_of("0123456789"), std::string::npos) << "'" << t << "'";
      if (i == 0) continue;
      // 8 px a character at font-size 12, half of each label either side.
      const double room = 4.0 * static_cast<double>(t.size() + labels[i - 1].second.size()) + 6;
      EXPECT_GE(labels[i].first - labels[i - 1].first, room) << labels[i - 1].second << " " << t;
    }
  }
}

}  // namespace
}  // namespace tom::coord
