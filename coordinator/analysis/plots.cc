#include "coordinator/analysis/plots.h"
#include "coordinator/analysis/tables.h"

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
// Automatic linear x ticks: at most this many steps over the axis (so at most
// one more label), whatever its span: 9 labels of up to 6 digits fit the
// plot's 510 px; grid() still skips a label that would touch its neighbour.
constexpr int kMaxXTicks = 8;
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

// "Nice" ticks (1, 2, 5 × 10^k) covering [lo, hi], at most `target` of them
// (the step is the first nice one at or above span / target); steps of at
// least 1 if `whole` (an axis of counts).
std::vector<double> nice_ticks(double lo, double hi, int target, bool whole = false) {
  const double span = hi - lo;
  const double raw = std::max(span / std::max(1, target), whole ? 1.0 : 0.0);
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

// Draws one LineChart: the frame and the axis ranges are fixed first, then
// each part of the picture is written in order (grid, bands, lines, legend).
class SvgChart {
 public:
  explicit SvgChart(const LineChart& c)
      : c_(c),
        bottom_(56 + 16.0 * static_cast<double>(c.notes.size())),
        pw_(c.width - kLeft - kRight),
        ph_(c.height - kTop - bottom_) {}

  std::string render() {
    Extent ex, ey;
    for (const auto& s : c_.series)
      for (const auto& p : s.points) {
        if (skipped(p)) continue;
        ex.add(p.x);
        ey.add(p.y);
        if (p.lo) ey.add(*p.lo);
        if (p.hi) ey.add(*p.hi);
      }
    if (c_.y_ref) ey.add(*c_.y_ref);
    frame();
    if (!ex.any) {
      o_ << "<text x=\"" << num(kLeft + pw_ / 2) << "\" y=\"" << num(kTop + ph_ / 2)
         << "\" text-anchor=\"middle\">no data</text>\n</svg>\n";
      return o_.str();
    }
    ranges(ex, ey);
    grid();
    bands();
    lines();
    legend();
    o_ << "</svg>\n";
    return o_.str();
  }

 private:
  static constexpr double kLeft = 70, kRight = 200, kTop = 40;

  bool skipped(const PlotPoint& p) const { return c_.log_x && !(p.x > 0); }
  double X(double x) const {
    const double v = c_.log_x ? std::log10(x) : x;
    return kLeft + (v - x0_) / (x1_ - x0_) * pw_;
  }
  double Y(double y) const { return kTop + ph_ - (y - y0_) / (y1_ - y0_) * ph_; }

  void frame() {
    o_ << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << c_.width << "\" height=\""
       << c_.height << "\" viewBox=\"0 0 " << c_.width << " " << c_.height
       << "\" font-family=\"DejaVu Sans, Arial, sans-serif\" font-size=\"12\">\n";
    o_ << "<title>" << html_escape(c_.title) << "</title>\n";
    o_ << "<rect x=\"0\" y=\"0\" width=\"" << c_.width << "\" height=\"" << c_.height
       << "\" fill=\"#ffffff\"/>\n";
    o_ << "<text x=\"" << num(kLeft + pw_ / 2) << "\" y=\"24\" text-anchor=\"middle\" "
       << "font-size=\"15\" font-weight=\"bold\">" << html_escape(c_.title) << "</text>\n";
    o_ << "<rect x=\"" << num(kLeft) << "\" y=\"" << num(kTop) << "\" width=\"" << num(pw_)
       << "\" height=\"" << num(ph_) << "\" fill=\"none\" stroke=\"#444444\"/>\n";
  }

  // Axis ranges, padded; a single value gets a window around it.
  void ranges(const Extent& ex, const Extent& ey) {
    x0_ = ex.lo;
    x1_ = ex.hi;
    if (c_.log_x) {
      x0_ = std::log10(x0_);
      x1_ = std::log10(x1_);
      const double pad = x1_ > x0_ ? 0.06 * (x1_ - x0_) : 0.3;
      x0_ -= pad;
      x1_ += pad;
    } else {
      const double pad = x1_ > x0_ ? 0.04 * (x1_ - x0_) : std::max(1.0, std::fabs(x0_) * 0.1);
      x0_ -= pad;
      x1_ += pad;
    }
    y0_ = ey.lo;
    y1_ = ey.hi;
    const double pad = y1_ > y0_ ? 0.08 * (y1_ - y0_) : std::max(1.0, std::fabs(y0_) * 0.05);
    y0_ -= pad;
    y1_ += pad;
  }

  std::vector<double> x_ticks() const {
    std::vector<double> xt = c_.x_ticks;
    if (!xt.empty()) return xt;
    if (!c_.log_x) return nice_ticks(x0_, x1_, kMaxXTicks, c_.x_whole);
    for (double d = std::floor(x0_); d <= x1_; d += 1)
      for (double m : {1.0, 2.0, 5.0}) {
        const double v = m * std::pow(10.0, d);
        if (std::log10(v) >= x0_ && std::log10(v) <= x1_) xt.push_back(v);
      }
    return xt;
  }

  // Grid lines, tick labels, the reference line and the axis labels.
  void grid() {
    for (double v : nice_ticks(y0_, y1_, 6)) {
      o_ << "<line x1=\"" << num(kLeft) << "\" y1=\"" << num(Y(v)) << "\" x2=\"" << num(kLeft + pw_)
         << "\" y2=\"" << num(Y(v)) << "\" stroke=\"#e4e4e4\"/>\n";
      o_ << "<text x=\"" << num(kLeft - 6) << "\" y=\"" << num(Y(v) + 4)
         << "\" text-anchor=\"end\">" << tick_text(v) << "</text>\n";
    }
    double last_label = -1e9;
    for (double v : x_ticks()) {
      if (c_.log_x && !(v > 0)) continue;
      const double px = X(v);
      if (px < kLeft - 0.5 || px > kLeft + pw_ + 0.5) continue;
      o_ << "<line x1=\"" << num(px) << "\" y1=\"" << num(kTop) << "\" x2=\"" << num(px)
         << "\" y2=\"" << num(kTop + ph_) << "\" stroke=\"#e4e4e4\"/>\n";
      const std::string label = tick_text(v);
      // Skip a label that would touch the previous one (e.g. 20, 25, 30 on a log axis).
      if (px - last_label < 8.0 * static_cast<double>(label.size()) + 6) continue;
      o_ << "<text x=\"" << num(px) << "\" y=\"" << num(kTop + ph_ + 16)
         << "\" text-anchor=\"middle\">" << label << "</text>\n";
      last_label = px;
    }
    if (c_.y_ref && *c_.y_ref >= y0_ && *c_.y_ref <= y1_)
      o_ << "<line x1=\"" << num(kLeft) << "\" y1=\"" << num(Y(*c_.y_ref)) << "\" x2=\""
         << num(kLeft + pw_) << "\" y2=\"" << num(Y(*c_.y_ref))
         << "\" stroke=\"#000000\" stroke-width=\"1\"/>\n";
    o_ << "<text x=\"" << num(kLeft + pw_ / 2) << "\" y=\"" << num(kTop + ph_ + 36)
       << "\" text-anchor=\"middle\">" << html_escape(c_.x_label) << "</text>\n";
    o_ << "<text transform=\"translate(18 " << num(kTop + ph_ / 2)
       << ") rotate(-90)\" text-anchor=\"middle\">" << html_escape(c_.y_label) << "</text>\n";
  }

  // One band polygon for a run of consecutive points with limits, or an error
  // bar for a lone one.
  void band(const PlotSeries& s, std::vector<const PlotPoint*>& seg) {
    if (seg.size() >= 2) {
      o_ << "<polygon fill=\"" << s.color << "\" fill-opacity=\"0.18\" stroke=\"none\" points=\"";
      for (const PlotPoint* p : seg) o_ << num(X(p->x)) << "," << num(Y(*p->hi)) << " ";
      for (auto it = seg.rbegin(); it != seg.rend(); ++it)
        o_ << num(X((*it)->x)) << "," << num(Y(*(*it)->lo)) << " ";
      o_ << "\"/>\n";
    } else if (seg.size() == 1) {
      const PlotPoint* p = seg[0];
      o_ << "<line x1=\"" << num(X(p->x)) << "\" y1=\"" << num(Y(*p->lo)) << "\" x2=\""
         << num(X(p->x)) << "\" y2=\"" << num(Y(*p->hi)) << "\" stroke=\"" << s.color
         << "\" stroke-opacity=\"0.5\" stroke-width=\"6\"/>\n";
    }
    seg.clear();
  }

  // Bands first, under the lines.
  void bands() {
    for (const auto& s : c_.series) {
      std::vector<const PlotPoint*> seg;
      for (const auto& p : s.points) {
        if (skipped(p)) continue;
        if (p.lo && p.hi)
          seg.push_back(&p);
        else
          band(s, seg);
      }
      band(s, seg);
    }
  }

  void lines() {
    for (const auto& s : c_.series) {
      std::ostringstream pts;
      int n = 0;
      for (const auto& p : s.points) {
        if (skipped(p)) continue;
        pts << num(X(p.x)) << "," << num(Y(p.y)) << " ";
        ++n;
      }
      if (n >= 2)
        o_ << "<polyline fill=\"none\" stroke=\"" << s.color << "\" stroke-width=\"2\""
           << (s.dashed ? " stroke-dasharray=\"6 4\"" : "") << " points=\"" << pts.str()
           << "\"/>\n";
      if (s.markers || n == 1)
        for (const auto& p : s.points) {
          if (skipped(p)) continue;
          o_ << "<circle cx=\"" << num(X(p.x)) << "\" cy=\"" << num(Y(p.y)) << "\" r=\"4\" fill=\""
             << (p.filled ? s.color : "#ffffff") << "\" stroke=\"" << s.color
             << "\" stroke-width=\"1.5\"/>\n";
        }
    }
  }

  // The legend to the right of the plot area, the notes below it.
  void legend() {
    double ly = kTop + 8;
    const double lx = kLeft + pw_ + 14;
    for (const auto& s : c_.series) {
      o_ << "<line x1=\"" << num(lx) << "\" y1=\"" << num(ly) << "\" x2=\"" << num(lx + 24)
         << "\" y2=\"" << num(ly) << "\" stroke=\"" << s.color << "\" stroke-width=\"2\""
         << (s.dashed ? " stroke-dasharray=\"6 4\"" : "") << "/>\n";
      o_ << "<text x=\"" << num(lx + 30) << "\" y=\"" << num(ly + 4) << "\">" << html_escape(s.name)
         << "</text>\n";
      ly += 18;
    }
    double ny = kTop + ph_ + 52;
    for (const auto& n : c_.notes) {
      o_ << "<text x=\"" << num(kLeft) << "\" y=\"" << num(ny)
         << "\" font-size=\"11\" fill=\"#555555\">" << html_escape(n) << "</text>\n";
      ny += 16;
    }
  }

  const LineChart& c_;
  const double bottom_, pw_, ph_;
  double x0_ = 0, x1_ = 0, y0_ = 0, y1_ = 0;
  std::ostringstream o_;
};

}  // namespace

std::string render_svg(const LineChart& c) {
  return SvgChart(c).render();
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
  c.x_whole = true;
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
