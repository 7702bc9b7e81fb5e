#include "coordinator/adaptive/replay.h"

#include <sstream>

#include "sim/base/error.h"

namespace tom::coord {
namespace {

const TableRow* find_row(const std::vector<TableSet>& sets, const std::string& axes_label,
                         const CellDecision& c) {
  for (const TableSet& s : sets) {
    if (sets.size() > 1 && s.label != axes_label) continue;
    for (const Table& t : s.tables) {
      if (t.id != c.table) continue;
      for (const TableRow& row : t.rows)
        if (row.cell.maps == c.maps &&
            std::vector<std::string>(row.keys.begin() + 1, row.keys.end()) == c.keys)
          return &row;
    }
  }
  return nullptr;
}

void refuse_missing(const std::vector<std::string>& ids, const std::vector<Job>& jobs,
                    const std::string& what) {
  if (ids.empty()) return;
  std::string list;
  for (size_t i = 0; i < ids.size() && i < 3; ++i)
    for (const Job& j : jobs)
      if (j.id == ids[i])
        list += (list.empty() ? "" : "; ") + j.id + " " + job_summary(j.descriptor);
  throw InputError("replay: the ledgers lack " + std::to_string(ids.size()) + " run(s) " + what +
                   " (" + list + (ids.size() > 3 ? "; ..." : "") + ")");
}

}  // namespace

Replay replay_adaptive(const Campaign& c, const std::map<std::string, RunRecord>& results) {
  if (!c.adaptive.present) throw InputError(c.source + ": no [adaptive] table: nothing to replay");
  const std::vector<Job> jobs = expand_jobs(c, 0);
  Replay r;
  r.plan = plan_adaptive(c, jobs, results);
  refuse_missing({r.plan.missing.begin(), r.plan.missing.end()}, jobs, "the rule asks for");
  std::vector<RunRecord> full;
  std::vector<std::string> absent;
  for (const Job& j : jobs) {
    if (j.kind != JobKind::kTrain) continue;
    const auto x = results.find(j.id);
    if (x == results.end())
      absent.push_back(j.id);
    else
      full.push_back(x->second);
  }
  refuse_missing(absent, jobs, "of the full grid");
  r.runs_full = r.plan.trainer_jobs;
  r.runs_used = r.plan.trainer_wanted;
  TableOptions opt;
  opt.paired = c.paired;
  opt.alpha = c.alpha;
  const auto full_sets = build_tables(full, opt);
  for (const HalvingGroup& h : r.plan.halving)
    for (const TableSet& s : full_sets)
      if (full_sets.size() == 1 || s.label == h.axes)
        if (const BestLr* b = find_best_lr(s, h.maps, h.arch))
          r.rates.push_back("maps=" + std::to_string(h.maps) +
                            (h.axes.empty() ? "" : " " + h.axes) + " " + h.arch + ": halving " +
                            (h.chosen ? format_double(*h.chosen) : "-") + ", full grid " +
                            format_double(b->lr));
  // Without sequential seeds, the rule's conclusions are the fixed tests on its runs.
  std::vector<CellDecision> cells;
  for (const LookGroup& l : r.plan.looks) cells.insert(cells.end(), l.cells.begin(), l.cells.end());
  if (!c.adaptive.sequential) {
    for (const TableSet& s : build_tables(plan_records(r.plan, results), opt))
      for (const Table& t : s.tables)
        for (const TableRow& row : t.rows) {
          CellDecision d;
          d.maps = row.cell.maps;
          d.axes = s.label;
          d.table = t.id;
          d.keys = std::vector<std::string>(row.keys.begin() + 1, row.keys.end());
          d.condition = row.cell.condition;
          d.seeds = std::min(row.cell.bel.n, row.cell.nobel.n);
          d.diff = row.cell.diff;
          d.p = row.cell.test.p;
          d.decision = row.cell.significant ? "significant" : "not significant";
          cells.push_back(d);
        }
  }
  for (const CellDecision& d : cells) {
    ReplayRow row;
    row.adaptive = d;
    if (const TableRow* f = find_row(full_sets, d.axes, d)) {
      row.full_diff = f->cell.diff;
      row.full_p = f->cell.test.p;
      row.full_significant = f->cell.significant;
    }
    const bool sig = d.decision == "significant";
    row.agree = sig == row.full_significant &&
                (!sig || (d.diff && row.full_diff && (*d.diff > 0) == (*row.full_diff > 0)));
    r.agree += row.agree;
    r.rows.push_back(row);
  }
  return r;
}

std::string render_replay_markdown(const Replay& r) {
  std::ostringstream o;
  o << "## Replay against the full grid\n\n"
    << "Runs used: " << r.runs_used << " of " << r.runs_full << " ("
    << format_fixed(100.0 * r.runs_used / std::max(1, r.runs_full), 1) << "%). Cells with the same "
    << "conclusion as the full grid: " << r.agree << " of " << r.rows.size() << ".\n\n";
  for (const std::string& s : r.rates) o << "- " << s << "\n";
  for (const std::string& s : r.plan.status_lines()) o << "- " << s << "\n";
  o << "\n| maps | table | row | full diff | full p | full | decision | look | seeds | diff | "
       "adjusted p | agree |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const ReplayRow& x : r.rows) {
    const CellDecision& d = x.adaptive;
    std::string row;
    for (const auto& k : d.keys) row += (row.empty() ? "" : " ") + k;
    o << "| " << d.maps << (d.axes.empty() ? "" : " " + d.axes) << " | " << d.table << " | "
      << (row.empty() ? "-" : row) << " | " << format_diff(x.full_diff) << " | "
      << (x.full_p ? format_fixed(*x.full_p, 3) : "n/a") << " | "
      << (x.full_significant ? "significant" : "not significant") << " | " << d.decision << " | "
      << (d.look ? std::to_string(d.look) : "-") << " | " << d.seeds << " | " << format_diff(d.diff)
      << " | " << (d.p_adjusted ? format_fixed(*d.p_adjusted, 3) : "-") << " | "
      << (x.agree ? "yes" : "**no**") << " |\n";
  }
  return o.str();
}

std::string render_replay_runs(const Replay& r, const std::vector<Job>& jobs) {
  std::ostringstream o;
  for (const Job& j : jobs)
    if (j.kind == JobKind::kTrain &&
        std::find(r.plan.wanted.begin(), r.plan.wanted.end(), j.id) != r.plan.wanted.end())
      o << j.id << "  " << job_summary(j.descriptor) << "\n";
  return o.str();
}

}  // namespace tom::coord
