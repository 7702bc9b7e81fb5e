#include "coordinator/plots.h"
#include "coordinator/tables.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>

namespace tom::coord {
namespace {

const char* const kPalette[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e",
                                "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"};
constexpr int kPaletteSize = sizeof kPalette / sizeof kPalette[0];
const char* const kBelColor = "#1f77b4";
const char* const kNobelColor = "#d62728";

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", v);
  return buf;
}

// Tick label without trailing zeros: 0.5, 10, 2.25.
std::string tick_text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", std::fabs(v) < 1e-12 ? 0.0 : v);
  return buf;
}

// "Nice" ticks (1, 2, 5 × 10^k) covering [lo, hi], about `target` of them.
std::vector<double> nice_ticks(double lo, double hi, int target) {
  const double span = hi - lo;
  const double raw = span / std::max(1, target);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * mag >= raw) {
      step = m * mag;
      break;
    }
  std::vector<double> t;
  for (double v = std::ceil(lo / step - 1e-9) * step; v <= hi + step * 1e-9; v += step)
    t.push_back(std::fabs(v) < step * 1e-9 ? 0.0 : v);
  return t;
}

struct Extent {
  double lo = 0, hi = 0;
  bool any = false;
  void add(double v) {
    if (!std::isfinite(v)) return;
    lo = any ? std::min(lo, v) : v;
    hi = any ? std::max(hi, v) : v;
    any = true;
  }
};

}  // namespace

std::string render_svg(const LineChart& c) {
  const double left = 70, right = 200, top = 40;
  const double bottom = 56 + 16.0 * static_cast<double>(c.notes.size());
  const double w = c.width, h = c.height;
  const double pw = w - left - right, ph = h - top - bottom;

  Extent ex, ey;
  for (const auto& s : c.series)
    for (const auto& p : s.points) {
      if (c.log_x && !(p.x > 0)) continue;
      ex.add(p.x);
      ey.add(p.y);
      if (p.lo) ey.add(*p.lo);
      if (p.hi) ey.add(*p.hi);
    }
  if (c.y_ref) ey.add(*c.y_ref);

  std::ostringstream o;
  o << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << c.width << "\" height=\"" << c.height
    << "\" viewBox=\"0 0 " << c.width << " " << c.height
    << "\" font-family=\"DejaVu Sans, Arial, sans-serif\" font-size=\"12\">\n";
  o << "<title>" << html_escape(c.title) << "</title>\n";
  o << "<rect x=\"0\" y=\"0\" width=\"" << c.width << "\" height=\"" << c.height
    << "\" fill=\"#ffffff\"/>\n";
  o << "<text x=\"" << num(left + pw / 2) << "\" y=\"24\" text-anchor=\"middle\" "
    << "font-size=\"15\" font-weight=\"bold\">" << html_escape(c.title) << "</text>\n";
  o << "<rect x=\"" << num(left) << "\" y=\"" << num(top) << "\" width=\"" << num(pw)
    << "\" height=\"" << num(ph) << "\" fill=\"none\" stroke=\"#444444\"/>\n";
  if (!ex.any) {
    o << "<text x=\"" << num(left + pw / 2) << "\" y=\"" << num(top + ph / 2)
      << "\" text-anchor=\"middle\">no data</text>\n</svg>\n";
    return o.str();
  }

  // Axis ranges, padded; a single value gets a window around it.
  double x0 = ex.lo, x1 = ex.hi;
  if (c.log_x) {
    x0 = std::log10(x0);
    x1 = std::log10(x1);
    const double pad = x1 > x0 ? 0.06 * (x1 - x0) : 0.3;
    x0 -= pad;
    x1 += pad;
  } else {
    const double pad = x1 > x0 ? 0.04 * (x1 - x0) : std::max(1.0, std::fabs(x0) * 0.1);
    x0 -= pad;
    x1 += pad;
  }
  double y0 = ey.lo, y1 = ey.hi;
  {
    const double pad = y1 > y0 ? 0.08 * (y1 - y0) : std::max(1.0, std::fabs(y0) * 0.05);
    y0 -= pad;
    y1 += pad;
  }
  auto X = [&](double x) {
    const double v = c.log_x ? std::log10(x) : x;
    return left + (v - x0) / (x1 - x0) * pw;
  };
  auto Y = [&](double y) { return top + ph - (y - y0) / (y1 - y0) * ph; };

  // Grid and ticks.
  std::vector<double> yt = nice_ticks(y0, y1, 6);
  for (double v : yt) {
    o << "<line x1=\"" << num(left) << "\" y1=\"" << num(Y(v)) << "\" x2=\"" << num(left + pw)
      << "\" y2=\"" << num(Y(v)) << "\" stroke=\"#e4e4e4\"/>\n";
    o << "<text x=\"" << num(left - 6) << "\" y=\"" << num(Y(v) + 4) << "\" text-anchor=\"end\">"
      << tick_text(v) << "</text>\n";
  }
  std::vector<double> xt = c.x_ticks;
  if (xt.empty()) {
    if (c.log_x) {
      for (double d = std::floor(x0); d <= x1; d += 1)
        for (double m : {1.0, 2.0, 5.0}) {
          const double v = m * std::pow(10.0, d);
          if (std::log10(v) >= x0 && std::log10(v) <= x1) xt.push_back(v);
        }
    } else {
      xt = nice_ticks(x0, x1, 8);
    }
  }
  double last_label = -1e9;
  for (double v : xt) {
    if (c.log_x && !(v > 0)) continue;
    const double px = X(v);
    if (px < left - 0.5 || px > left + pw + 0.5) continue;
    o << "<line x1=\"" << num(px) << "\" y1=\"" << num(top) << "\" x2=\"" << num(px) << "\" y2=\""
      << num(top + ph) << "\" stroke=\"#e4e4e4\"/>\n";
    const std::string label = tick_text(v);
    // Skip a label that would touch the previous one (e.g. 20, 25, 30 on a log axis).
    if (px - last_label < 8.0 * static_cast<double>(label.size()) + 6) continue;
    o << "<text x=\"" << num(px) << "\" y=\"" << num(top + ph + 16) << "\" text-anchor=\"middle\">"
      << label << "</text>\n";
    last_label = px;
  }
  if (c.y_ref && *c.y_ref >= y0 && *c.y_ref <= y1)
    o << "<line x1=\"" << num(left) << "\" y1=\"" << num(Y(*c.y_ref)) << "\" x2=\""
      << num(left + pw) << "\" y2=\"" << num(Y(*c.y_ref))
      << "\" stroke=\"#000000\" stroke-width=\"1\"/>\n";
  o << "<text x=\"" << num(left + pw / 2) << "\" y=\"" << num(top + ph + 36)
    << "\" text-anchor=\"middle\">" << html_escape(c.x_label) << "</text>\n";
  o << "<text transform=\"translate(18 " << num(top + ph / 2)
    << ") rotate(-90)\" text-anchor=\"middle\">" << html_escape(c.y_label) << "</text>\n";

  // Bands first (under the lines), one polygon per run of consecutive points with limits.
  for (const auto& s : c.series) {
    std::vector<const PlotPoint*> seg;
    auto flush = [&] {
      if (seg.size() >= 2) {
        o << "<polygon fill=\"" << s.color << "\" fill-opacity=\"0.18\" stroke=\"none\" points=\"";
        for (const PlotPoint* p : seg) o << num(X(p->x)) << "," << num(Y(*p->hi)) << " ";
        for (auto it = seg.rbegin(); it != seg.rend(); ++it)
          o << num(X((*it)->x)) << "," << num(Y(*(*it)->lo)) << " ";
        o << "\"/>\n";
      } else if (seg.size() == 1) {  // a lone band point: an error bar
        const PlotPoint* p = seg[0];
        o << "<line x1=\"" << num(X(p->x)) << "\" y1=\"" << num(Y(*p->lo)) << "\" x2=\""
          << num(X(p->x)) << "\" y2=\"" << num(Y(*p->hi)) << "\" stroke=\"" << s.color
          << "\" stroke-opacity=\"0.5\" stroke-width=\"6\"/>\n";
      }
      seg.clear();
    };
    for (const auto& p : s.points) {
      if (c.log_x && !(p.x > 0)) continue;
      if (p.lo && p.hi)
        seg.push_back(&p);
      else
        flush();
    }
    flush();
  }
  for (const auto& s : c.series) {
    std::ostringstream pts;
    int n = 0;
    for (const auto& p : s.points) {
      if (c.log_x && !(p.x > 0)) continue;
      pts << num(X(p.x)) << "," << num(Y(p.y)) << " ";
      ++n;
    }
    if (n >= 2)
      o << "<polyline fill=\"none\" stroke=\"" << s.color << "\" stroke-width=\"2\""
        << (s.dashed ? " stroke-dasharray=\"6 4\"" : "") << " points=\"" << pts.str() << "\"/>\n";
    if (s.markers || n == 1)
      for (const auto& p : s.points) {
        if (c.log_x && !(p.x > 0)) continue;
        o << "<circle cx=\"" << num(X(p.x)) << "\" cy=\"" << num(Y(p.y)) << "\" r=\"4\" fill=\""
          << (p.filled ? s.color : "#ffffff") << "\" stroke=\"" << s.color
          << "\" stroke-width=\"1.5\"/>\n";
      }
  }

  // Legend to the right of the plot area.
  double ly = top + 8;
  const double lx = left + pw + 14;
  for (const auto& s : c.series) {
    o << "<line x1=\"" << num(lx) << "\" y1=\"" << num(ly) << "\" x2=\"" << num(lx + 24)
      << "\" y2=\"" << num(ly) << "\" stroke=\"" << s.color << "\" stroke-width=\"2\""
      << (s.dashed ? " stroke-dasharray=\"6 4\"" : "") << "/>\n";
    o << "<text x=\"" << num(lx + 30) << "\" y=\"" << num(ly + 4) << "\">" << html_escape(s.name)
      << "</text>\n";
    ly += 18;
  }
  double ny = top + ph + 52;
  for (const auto& n : c.notes) {
    o << "<text x=\"" << num(left) << "\" y=\"" << num(ny)
      << "\" font-size=\"11\" fill=\"#555555\">" << html_escape(n) << "</text>\n";
    ny += 16;
  }
  o << "</svg>\n";
  return o.str();
}

LineChart accuracy_chart(const TableSet& set, const std::string& condition,
                         const TableOptions& opt) {
  LineChart c;
  c.title = "Target accuracy (" + condition + ")" + (set.label.empty() ? "" : ", " + set.label);
  c.x_label = "train maps";
  c.y_label = "target accuracy (%)";
  const std::vector<int> maps = map_counts(set);
  if (!maps.empty() && maps.back() >= 8 * maps.front()) c.log_x = true;
  PlotSeries bel{"bel", kBelColor, false, true, {}};
  PlotSeries nobel{"nobel", kNobelColor, true, true, {}};
  for (int m : maps) {
    const Cell cell = compare_condition(set, m, condition, opt);
    c.x_ticks.push_back(m);
    for (auto [s, arm] : {std::pair<PlotSeries*, const Summary*>{&bel, &cell.bel},
                          std::pair<PlotSeries*, const Summary*>{&nobel, &cell.nobel}}) {
      if (arm->n == 0) continue;
      PlotPoint p;
      p.x = m;
      p.y = arm->mean;
      if (arm->variance) {
        const double sd = std::sqrt(*arm->variance);
        p.lo = p.y - sd;
        p.hi = p.y + sd;
      }
      s->points.push_back(p);
    }
  }
  c.series = {bel, nobel};
  c.notes.push_back("Mean over seeds at each architecture's best learning rate; band: ±1 s.d.");
  return c;
}

LineChart gain_chart(const TableSet& set, const std::vector<std::string>& conditions,
                     const std::string& title, const TableOptions& opt) {
  LineChart c;
  c.title = title + (set.label.empty() ? "" : ", " + set.label);
  c.x_label = "train maps";
  c.y_label = "gain bel - nobel (points of %)";
  c.y_ref = 0.0;
  const std::vector<int> maps = map_counts(set);
  if (!maps.empty() && maps.back() >= 8 * maps.front()) c.log_x = true;
  for (int m : maps) c.x_ticks.push_back(m);
  // seen / unseen of the same k share a colour; unseen is dashed.
  std::map<std::string, int> colour_of;
  auto ends_with = [](const std::string& s, const std::string& tail) {
    return s.size() > tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
  };
  for (const auto& cond : conditions) {
    PlotSeries s;
    s.name = cond;
    s.dashed = ends_with(cond, "-unseen");
    const std::string base = s.dashed                   ? cond.substr(0, cond.size() - 7)
                             : ends_with(cond, "-seen") ? cond.substr(0, cond.size() - 5)
                                                        : cond;
    for (int m : maps) {
      const Cell cell = compare_condition(set, m, cond, opt);
      if (!cell.diff) continue;
      PlotPoint p;
      p.x = m;
      p.y = *cell.diff;
      p.filled = cell.significant;
      s.points.push_back(p);
    }
    if (s.points.empty()) continue;
    const int colour = colour_of.emplace(base, static_cast<int>(colour_of.size())).first->second;
    s.color = kPalette[colour % kPaletteSize];
    c.series.push_back(std::move(s));
  }
  c.notes.push_back("Filled marker: p < " + tick_text(opt.alpha) + " (" +
                    (opt.paired ? "paired t-test" : "Welch t-test") +
                    "); hollow: not significant.");
  return c;
}

LineChart learning_curve_chart(const std::vector<RunRecord>& runs, const std::string& title) {
  LineChart c;
  c.title = title;
  c.x_label = "epoch";
  c.y_label = "validation target accuracy (%)";
  int colour = 0;
  for (const auto& r : runs) {
    PlotSeries s;
    s.name = r.arch + " lr " + format_double(r.lr) + " seed " + std::to_string(r.seed);
    s.color = kPalette[colour % kPaletteSize];
    s.dashed = r.arch == "nobel";
    s.markers = r.val_curve.size() <= 40;
    for (size_t e = 0; e < r.val_curve.size(); ++e)
      s.points.push_back({static_cast<double>(e + 1), 100.0 * r.val_curve[e], {}, {}, true});
    c.series.push_back(std::move(s));
    ++colour;
  }
  c.notes.push_back("One line per run (" + std::to_string(runs.size()) +
                    "); validation split taken by map from the training maps.");
  return c;
}

}  // namespace tom::coord
