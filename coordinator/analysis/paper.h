// The paper's reported numbers (Bianco & Ognibene, ICRA 2023; the rows at 5 and
// 25 training maps of ../shared/paper/reported-numbers.md) and the readings
// table: for each world point of a readings sweep, the ceiling of every
// reported row beside the paper's number, and whether the reading is possible
// (no reported number more than kPossibleMargin points above its ceiling).
// Pure data and pure functions; thread-safe.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "coordinator/analysis/bounds.h"
#include "coordinator/analysis/tables.h"

namespace tom::coord {

// A reading is refuted by a row whose paper number lies more than this many
// points above the reading's ceiling (docs/fidelity.md, "Readings").
constexpr double kPossibleMargin = 2.0;

// One reported row: its name as the paper's tables give it, the tomsweep
// condition that reads it, and the accuracies (%) at 25 and, where reported, 5
// training maps.
struct PaperRow {
  std::string name;       // "neglected-1, not visible"
  std::string condition;  // "neglected-1-unseen"
  double bel25 = 0, nobel25 = 0;
  std::optional<double> bel5, nobel5;
  double highest() const;  // the largest of the reported numbers
};

// Every row of reported-numbers.md, in the paper's order.
const std::vector<PaperRow>& paper_rows();

// The verdict on one world point.
struct ReadingVerdict {
  std::vector<std::string> refuted_by;  // names of the rows above the ceiling + margin
  std::vector<std::string> missing;     // rows whose condition the point did not bound
  bool possible() const { return refuted_by.empty() && missing.empty(); }
};
ReadingVerdict judge_reading(const WorldRow& row);

// Markdown: one table of readings (phase mix, mean trajectory length, verdict)
// and one of ceilings (rows of the paper x readings, the paper's number
// beside). Empty for no rows.
std::string render_readings_markdown(const std::vector<WorldRow>& rows);

// Markdown: every reported row at the map counts the paper reports it for (5
// and 25) that `set` trained, for BEL and NoBEL: the paper's number, the set's
// mean ± s.d. over seeds (each architecture at its best learning rate), the
// difference, and the reachable bound (ceiling). Empty when the set trained
// neither 5 nor 25 maps.
std::string render_paper_comparison(const TableSet& set, const TableOptions& opt = {});

}  // namespace tom::coord
