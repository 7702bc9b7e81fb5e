#include "coordinator/adaptive/plan.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "coordinator/analysis/ledger_records.h"
#include "sim/base/error.h"

namespace tom::coord {
namespace {

using nlohmann::json;

std::string axes_label(const json& axes) {
  std::string out;
  for (auto it = axes.begin(); it != axes.end(); ++it) {
    out += out.empty() ? "" : " ";
    out += it.key() + "=" +
           (it.value().is_string() ? it.value().get<std::string>() : it.value().dump());
  }
  return out;
}

std::string group_name(int maps, const std::string& axes) {
  return "maps=" + std::to_string(maps) + (axes.empty() ? "" : " " + axes);
}

// The trainer jobs of one (map count, axes): arch -> lr -> job id by seed index.
struct Group {
  int maps = 0;
  std::string axes;
  std::map<std::string, std::map<double, std::vector<std::string>>> ids;
};

class Planner {
 public:
  Planner(const Campaign& c, const std::vector<Job>& jobs,
          const std::map<std::string, RunRecord>& results)
      : c_(c), a_(c.adaptive), jobs_(jobs), results_(results) {
    if (a_.sequential) {
      std::vector<double> t;
      for (int n : a_.looks) t.push_back(static_cast<double>(n) / a_.looks.back());
      p_.bounds = group_sequential_bounds(parse_spending(a_.spending), c.alpha, t);
    }
  }

  AdaptivePlan run() {
    index_jobs();
    for (auto& [key, g] : groups_) plan_group(g);
    for (const Job& j : jobs_)
      if (wanted_.count(j.id)) p_.wanted.push_back(j.id);
    bool done = p_.missing.empty();
    for (const auto& h : p_.halving) done = done && h.chosen.has_value();
    for (const auto& l : p_.looks) done = done && l.stopped;
    p_.complete = done;
    return std::move(p_);
  }

 private:
  void index_jobs() {
    for (const Job& j : jobs_) {
      if (j.kind != JobKind::kTrain) {
        wanted_.insert(j.id);  // datasets and bounds: always (the ledger tracks them)
        continue;
      }
      ++p_.trainer_jobs;
      const TrainJob t = train_job(j.descriptor, "job " + j.id);
      const auto s = std::find(c_.seeds.begin(), c_.seeds.end(), t.seed);
      if (s == c_.seeds.end()) throw InputError("job " + j.id + ": seed not in the grid");
      const std::string axes = axes_label(t.axes);
      Group& g = groups_[{t.maps, axes}];
      g.maps = t.maps;
      g.axes = axes;
      auto& v = g.ids[t.arch][t.lr];
      const size_t idx = static_cast<size_t>(s - c_.seeds.begin());
      if (v.size() <= idx) v.resize(c_.seeds.size());
      v[idx] = j.id;
    }
  }

  void want(const std::string& id) {
    if (!wanted_.insert(id).second) return;
    if (!results_.count(id)) p_.missing.insert(id);
  }

  // Wants the runs of `rates` of `arch` with the first n seeds; true if all are in.
  bool want_runs(const Group& g, const std::string& arch, const std::vector<double>& rates, int n,
                 std::vector<const RunRecord*>* out = nullptr) {
    bool all = true;
    for (double lr : rates) {
      const auto& ids = g.ids.at(arch).at(lr);
      for (int i = 0; i < n; ++i) {
        if (ids[i].empty()) throw InputError("adaptive plan: a grid point has no job");
        want(ids[i]);
        const auto r = results_.find(ids[i]);
        if (r == results_.end()) {
          all = false;
        } else {
          check_record(r->second, g, arch, lr, c_.seeds[i]);
          if (out) out->push_back(&r->second);
        }
      }
    }
    return all;
  }

  static void check_record(const RunRecord& r, const Group& g, const std::string& arch, double lr,
                           uint64_t seed) {
    if (r.maps != g.maps || r.arch != arch || r.lr != lr || static_cast<uint64_t>(r.seed) != seed)
      throw InputError("job " + r.job_id + ": its result is of another grid point (maps " +
                       std::to_string(r.maps) + ", " + r.arch + ", seed " + std::to_string(r.seed) +
                       ")");
  }

  std::optional<double> halve(const Group& g, const std::string& arch) {
    HalvingGroup h;
    h.maps = g.maps;
    h.axes = g.axes;
    h.arch = arch;
    const int max_seeds = static_cast<int>(c_.seeds.size());
    std::vector<double> alive;
    for (const auto& [lr, ids] : g.ids.at(arch)) alive.push_back(lr);
    for (int n = a_.rung_seeds;; n *= 2) {
      Rung r;
      r.seeds = std::min(n, max_seeds);
      std::vector<const RunRecord*> runs;
      const bool in = want_runs(g, arch, alive, r.seeds, &runs);
      for (double lr : alive) {
        RateScore s;
        s.lr = lr;
        double sum = 0;
        for (const RunRecord* x : runs)
          if (x->lr == lr) {
            ++s.runs;
            sum += x->diverged.empty() ? x->val_accuracy : 0.0;
          }
        s.mean_val = s.runs ? sum / s.runs : 0;
        r.rates.push_back(s);
      }
      if (!in) {
        h.rungs.push_back(r);
        break;
      }
      r.decided = true;
      // The better half by mean validation accuracy; ties: the smaller rate
      // (the tables' rule). At the last seed count one rate is kept.
      std::vector<RateScore> order = r.rates;
      std::stable_sort(order.begin(), order.end(), [](const RateScore& x, const RateScore& y) {
        return x.mean_val > y.mean_val;
      });
      const size_t keep = r.seeds == max_seeds ? 1 : std::max<size_t>(1, alive.size() / 2);
      std::vector<double> next;
      for (size_t i = 0; i < keep; ++i) next.push_back(order[i].lr);
      std::sort(next.begin(), next.end());
      for (RateScore& s : r.rates) s.kept = std::count(next.begin(), next.end(), s.lr) > 0;
      h.rungs.push_back(r);
      alive = next;
      if (alive.size() == 1) {
        h.chosen = alive[0];
        break;
      }
    }
    const auto chosen = h.chosen;
    p_.halving.push_back(std::move(h));
    return chosen;
  }

  // Tests every open cell of `look` on the runs in hand.
  void test_cells(LookGroup& l, int look, const std::vector<RunRecord>& records) {
    TableOptions opt;
    opt.paired = c_.paired;
    opt.alpha = c_.alpha;
    const auto sets = build_tables(records, opt);
    const int last = static_cast<int>(a_.looks.size()) - 1;
    for (const TableSet& set : sets)
      for (const Table& t : set.tables) {
        if (!a_.tables.empty() &&
            std::find(a_.tables.begin(), a_.tables.end(), t.id) == a_.tables.end())
          continue;
        for (const TableRow& row : t.rows) {
          if (row.cell.maps != l.maps || row.keys.empty()) continue;
          std::vector<std::string> keys(row.keys.begin() + 1, row.keys.end());
          CellDecision* cell = find_cell(l, t.id, keys, row.cell.condition);
          if (cell->decision != "open") continue;
          const Cell& x = row.cell;
          cell->seeds = a_.looks[look];
          cell->diff = x.diff;
          cell->p = x.test.p;
          cell->boundary = p_.bounds.z[look];
          if (!x.test.p) {
            // Too few values to test (e.g. a condition without samples).
            if (look == last) cell->decision = "not significant", cell->look = look + 1;
            continue;
          }
          cell->z = z_of_two_sided_p(*x.test.p);
          cell->power = conditional_power(p_.bounds, look, cell->z);
          if (cell->z >= p_.bounds.z[look])
            cell->decision = "significant";
          else if (look == last)
            cell->decision = "not significant";
          else if (cell->power < a_.futility)
            cell->decision = "futile";
          if (cell->decision != "open") {
            cell->look = look + 1;
            cell->p_adjusted = stagewise_p(p_.bounds, look, cell->z);
          }
        }
      }
  }

  static CellDecision* find_cell(LookGroup& l, const std::string& table,
                                 const std::vector<std::string>& keys,
                                 const std::string& condition) {
    for (CellDecision& c : l.cells)
      if (c.table == table && c.keys == keys) return &c;
    CellDecision c;
    c.maps = l.maps;
    c.axes = l.axes;
    c.table = table;
    c.keys = keys;
    c.condition = condition;
    l.cells.push_back(std::move(c));
    return &l.cells.back();
  }

  void plan_group(const Group& g) {
    std::map<std::string, std::vector<double>> rates;
    bool chosen = true;
    for (const auto& [arch, by_lr] : g.ids) {
      if (a_.halving) {
        const auto lr = halve(g, arch);
        if (lr) rates[arch] = {*lr};
        chosen = chosen && lr.has_value();
      } else {
        for (const auto& [lr, ids] : by_lr) rates[arch].push_back(lr);
      }
    }
    LookGroup l;
    l.maps = g.maps;
    l.axes = g.axes;
    if (chosen) {
      if (!a_.sequential) {
        l.seeds = static_cast<int>(c_.seeds.size());
        bool in = true;
        for (const auto& [arch, rs] : rates) in = want_runs(g, arch, rs, l.seeds) && in;
        l.stopped = in;
        l.looks_done = in ? 1 : 0;
      } else {
        run_looks(g, rates, l);
      }
      for (const auto& [arch, rs] : rates)
        for (double lr : rs)
          for (int i = 0; i < l.seeds; ++i) p_.table_jobs.insert(g.ids.at(arch).at(lr)[i]);
    }
    p_.looks.push_back(std::move(l));
  }

  void run_looks(const Group& g, const std::map<std::string, std::vector<double>>& rates,
                 LookGroup& l) {
    const int k_max = static_cast<int>(a_.looks.size());
    for (int k = 0; k < k_max; ++k) {
      l.seeds = a_.looks[k];
      std::vector<const RunRecord*> runs;
      bool in = true;
      for (const auto& [arch, rs] : rates) in = want_runs(g, arch, rs, l.seeds, &runs) && in;
      if (!in) return;
      std::vector<RunRecord> records;
      for (const RunRecord* r : runs) records.push_back(*r);
      test_cells(l, k, records);
      l.looks_done = k + 1;
      const bool all = std::all_of(l.cells.begin(), l.cells.end(),
                                   [](const CellDecision& c) { return c.decision != "open"; });
      if (all || k + 1 == k_max) {
        l.stopped = true;
        return;
      }
    }
  }

  const Campaign& c_;
  const Campaign::Adaptive& a_;
  const std::vector<Job>& jobs_;
  const std::map<std::string, RunRecord>& results_;
  std::map<std::pair<int, std::string>, Group> groups_;
  std::set<std::string> wanted_;
  AdaptivePlan p_;
};

}  // namespace

AdaptivePlan plan_adaptive(const Campaign& c, const std::vector<Job>& jobs,
                           const std::map<std::string, RunRecord>& results) {
  AdaptivePlan p = Planner(c, jobs, results).run();
  const std::set<std::string> wanted(p.wanted.begin(), p.wanted.end());
  for (const Job& j : jobs)
    if (j.kind == JobKind::kTrain && wanted.count(j.id)) ++p.trainer_wanted;
  return p;
}

AdaptivePlan plan_from_ledger(const Ledger& ledger) {
  const Campaign c = campaign_from_spec(ledger.spec());
  std::map<std::string, RunRecord> results;
  for (RunRecord& r : run_records(ledger)) results[r.job_id] = std::move(r);
  return plan_adaptive(c, expand_jobs(c, 0), results);
}

void adapt_report(const Ledger& ledger, std::vector<RunRecord>& records, ReportOptions& options) {
  if (!ledger.spec().contains("adaptive")) return;
  const Campaign c = campaign_from_spec(ledger.spec());
  std::map<std::string, RunRecord> results;
  for (RunRecord& r : records) results[r.job_id] = std::move(r);
  const AdaptivePlan plan = plan_adaptive(c, expand_jobs(c, 0), results);
  records = plan_records(plan, results);
  std::string rule;
  for (const std::string& s : describe_adaptive(c)) rule += "- " + s + "\n";
  std::string md = render_adaptive_markdown(plan);
  md.insert(md.find("\n\n") + 2,
            "The rule (docs/campaigns.md, \"Adaptive campaigns\"):\n\n" + rule + "\n");
  options.extra_markdown += "\n" + md;
  options.extra_files.emplace_back("adaptive.csv", render_adaptive_csv(plan));
}

std::vector<std::string> describe_adaptive(const Campaign& c) {
  const Campaign::Adaptive& a = c.adaptive;
  std::vector<std::string> out;
  if (!a.present) return out;
  if (a.halving)
    out.push_back("learning rates halved per (maps, arch) on mean validation accuracy: " +
                  std::to_string(c.lr.size()) + " rates from " + std::to_string(a.rung_seeds) +
                  " seeds each, the better half on with twice the seeds, until one is left");
  if (a.sequential) {
    std::string looks;
    for (int n : a.looks) looks += (looks.empty() ? "" : ", ") + std::to_string(n);
    std::string z;
    std::vector<double> t;
    for (int n : a.looks) t.push_back(static_cast<double>(n) / a.looks.back());
    const Boundaries b = group_sequential_bounds(parse_spending(a.spending), c.alpha, t);
    for (double v : b.z) z += (z.empty() ? "" : ", ") + format_fixed(v, 3);
    out.push_back("seeds sequential: looks at " + looks + " seeds per arm, " + a.spending +
                  " alpha spending (two-sided alpha " + format_double(c.alpha) +
                  ", |z| boundaries " + z + "), futile below conditional power " +
                  format_double(a.futility));
  }
  return out;
}

std::vector<RunRecord> plan_records(const AdaptivePlan& plan,
                                    const std::map<std::string, RunRecord>& results) {
  std::vector<RunRecord> out;
  for (const std::string& id : plan.wanted)
    if (plan.table_jobs.count(id))
      if (const auto r = results.find(id); r != results.end()) out.push_back(r->second);
  return out;
}

std::string format_fixed(double v, int digits) {
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(digits);
  o << v;
  return o.str();
}

std::vector<std::string> AdaptivePlan::status_lines() const {
  std::vector<std::string> out;
  for (const HalvingGroup& h : halving) {
    std::string s = group_name(h.maps, h.axes) + " " + h.arch + ": ";
    const Rung& r = h.rungs.back();
    if (h.chosen)
      s += "lr " + format_double(*h.chosen) + " chosen at rung " + std::to_string(h.rungs.size());
    else
      s += "rung " + std::to_string(h.rungs.size()) + " (" + std::to_string(r.rates.size()) +
           " rates x " + std::to_string(r.seeds) + " seeds) running";
    out.push_back(s);
  }
  for (const LookGroup& l : looks) {
    std::string s = group_name(l.maps, l.axes) + ": ";
    if (l.seeds == 0) {
      s += "waiting for the learning rates";
    } else if (l.cells.empty() && l.stopped) {
      s += "all " + std::to_string(l.seeds) + " seeds done";
    } else if (l.cells.empty()) {
      s += std::to_string(l.seeds) + " seeds per arm running";
    } else {
      const auto decided = std::count_if(l.cells.begin(), l.cells.end(), [](const CellDecision& c) {
        return c.decision != "open";
      });
      s += "look " + std::to_string(l.looks_done) + " done, " + std::to_string(decided) + " of " +
           std::to_string(l.cells.size()) + " cells decided";
      s += l.stopped ? ", stopped at " + std::to_string(l.seeds) + " seeds"
                     : "; " + std::to_string(l.seeds) + " seeds per arm running";
    }
    out.push_back(s);
  }
  return out;
}

std::string render_adaptive_markdown(const AdaptivePlan& plan) {
  std::ostringstream o;
  o << "## Adaptive plan\n\n";
  o << plan.trainer_wanted << " of " << plan.trainer_jobs << " trainer runs"
    << (plan.complete ? "" : " so far") << ".\n\n";
  for (const std::string& s : plan.status_lines()) o << "- " << s << "\n";
  if (!plan.halving.empty()) {
    o << "\n### Learning-rate halving\n\n| group | rung | seeds | lr | runs | mean val (%) | kept "
         "|\n"
         "|---|---|---|---|---|---|---|\n";
    for (const HalvingGroup& h : plan.halving)
      for (size_t r = 0; r < h.rungs.size(); ++r)
        for (const RateScore& s : h.rungs[r].rates)
          o << "| " << group_name(h.maps, h.axes) << " " << h.arch << " | " << r + 1 << " | "
            << h.rungs[r].seeds << " | " << format_double(s.lr) << " | " << s.runs << " | "
            << format_fixed(100 * s.mean_val, 2) << " | "
            << (h.rungs[r].decided ? (s.kept ? "yes" : "no") : "running") << " |\n";
  }
  bool cells = false;
  for (const LookGroup& l : plan.looks) cells = cells || !l.cells.empty();
  if (cells) {
    o << "\n### Sequential decisions (BEL - NoBEL)\n\n"
         "| maps | table | row | look | seeds | diff | z | boundary | p | adjusted p | decision |\n"
         "|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (const LookGroup& l : plan.looks)
      for (const CellDecision& c : l.cells) {
        std::string row;
        for (const auto& k : c.keys) row += (row.empty() ? "" : " ") + k;
        o << "| " << group_name(c.maps, c.axes).substr(5) << " | " << c.table << " | "
          << (row.empty() ? c.condition : row) << " | " << (c.look ? std::to_string(c.look) : "-")
          << " | " << c.seeds << " | " << format_diff(c.diff) << " | " << format_fixed(c.z, 2)
          << " | " << format_fixed(c.boundary, 3) << " | " << (c.p ? format_fixed(*c.p, 3) : "n/a")
          << " | " << (c.p_adjusted ? format_fixed(*c.p_adjusted, 3) : "-") << " | " << c.decision
          << " |\n";
      }
  }
  return o.str();
}

std::string render_adaptive_csv(const AdaptivePlan& plan) {
  std::ostringstream o;
  write_csv_row(o, {"maps", "axes", "table", "keys", "condition", "look", "seeds", "diff", "z",
                    "boundary", "p", "p_adjusted", "power", "decision"});
  for (const LookGroup& l : plan.looks)
    for (const CellDecision& c : l.cells) {
      std::string keys;
      for (const auto& k : c.keys) keys += (keys.empty() ? "" : " ") + k;
      write_csv_row(
          o,
          {std::to_string(c.maps), c.axes, c.table, keys, c.condition, std::to_string(c.look),
           std::to_string(c.seeds), c.diff ? format_double(*c.diff) : "", format_double(c.z),
           format_double(c.boundary), c.p ? format_double(*c.p) : "",
           c.p_adjusted ? format_double(*c.p_adjusted) : "", format_double(c.power), c.decision});
    }
  return o.str();
}

}  // namespace tom::coord
