// SVG plots of a campaign, written directly (no plotting library): a small line
// chart with optional ±bands, markers, a log x axis and a legend, plus the three
// plots of the report. Every function returns a complete standalone SVG document
// (UTF-8, no external references). Pure and thread-safe.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "coordinator/analysis/results.h"
#include "coordinator/analysis/tables.h"

namespace tom::coord {

struct PlotPoint {
  double x = 0, y = 0;
  std::optional<double> lo, hi;  // band limits at x (both or neither)
  bool filled = true;            // marker filled (e.g. significant) or hollow
};

struct PlotSeries {
  std::string name;   // legend text
  std::string color;  // any SVG colour, e.g. "#1f77b4"
  bool dashed = false;
  bool markers = true;
  std::vector<PlotPoint> points;  // drawn in this order
};

struct LineChart {
  std::string title, x_label, y_label;
  bool log_x = false;              // needs every x > 0
  std::vector<double> x_ticks;     // empty: chosen automatically
  bool x_whole = false;            // automatic x ticks at whole numbers only (epochs)
  std::optional<double> y_ref;     // a horizontal reference line (0 for gains)
  std::vector<std::string> notes;  // lines under the chart
  int width = 780, height = 460;
  std::vector<PlotSeries> series;
};

// Renders `chart` as SVG. A chart without points gives a frame saying "no data".
std::string render_svg(const LineChart& chart);

// Target accuracy (%) vs train maps for bel and nobel in `condition`, each at its best
// learning rate, with ±1 s.d. bands over seeds. Log x axis when the counts span ≥ 8×.
LineChart accuracy_chart(const TableSet& set, const std::string& condition,
                         const TableOptions& opt = {});

// Gain bel − nobel (points of %) vs train maps, one line per condition that has data;
// filled markers where p < alpha, hollow otherwise. Conditions without data are skipped.
LineChart gain_chart(const TableSet& set, const std::vector<std::string>& conditions,
                     const std::string& title, const TableOptions& opt = {});

// Validation target accuracy (%) per epoch of each run.
LineChart learning_curve_chart(const std::vector<RunRecord>& runs, const std::string& title);

}  // namespace tom::coord
