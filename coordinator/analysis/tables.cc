#include "coordinator/analysis/tables.h"

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <sstream>

#include "sim/base/error.h"

namespace tom::coord {
namespace {

const char* const kArchs[2] = {"bel", "nobel"};

// Orders axis values numerically when both are numbers, as text otherwise.
bool value_less(const std::string& a, const std::string& b) {
  double x = 0, y = 0;
  const auto ra = std::from_chars(a.data(), a.data() + a.size(), x);
  const auto rb = std::from_chars(b.data(), b.data() + b.size(), y);
  const bool na = ra.ec == std::errc() && ra.ptr == a.data() + a.size() && !a.empty();
  const bool nb = rb.ec == std::errc() && rb.ptr == b.data() + b.size() && !b.empty();
  if (na && nb && x != y) return x < y;
  if (na != nb) return na;  // numbers first
  return a < b;
}

bool has_condition(const TableSet& set, int maps, const std::string& cond) {
  for (const auto& r : set.runs)
    if (r.maps == maps && r.accuracy.count(cond)) return true;
  return false;
}

// The S of every agent-S condition in the set, descending.
std::vector<long> agent_sims(const TableSet& set) {
  std::set<long> s;
  for (const auto& r : set.runs)
    for (const auto& [c, v] : r.accuracy) {
      if (c.rfind("agent-", 0) != 0) continue;
      long n = 0;
      const std::string t = c.substr(6);
      const auto res = std::from_chars(t.data(), t.data() + t.size(), n);
      if (res.ec == std::errc() && res.ptr == t.data() + t.size() && !t.empty()) s.insert(n);
    }
  return std::vector<long>(s.rbegin(), s.rend());
}

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

// One line naming the set's diverged runs (at most 10), for set.omitted.
std::string diverged_line(const TableSet& set) {
  std::string s = std::to_string(set.diverged.size()) +
                  " run(s) diverged (non-finite training loss) and are left out of every mean:";
  const size_t shown = std::min<size_t>(set.diverged.size(), 10);
  for (size_t i = 0; i < shown; ++i) {
    const RunRecord& r = set.diverged[i];
    s += std::string(i ? ";" : "") + " " + r.arch + " maps " + std::to_string(r.maps) + " lr " +
         format_double(r.lr) + " seed " + std::to_string(r.seed) + " (" + r.diverged + ")";
  }
  if (set.diverged.size() > shown)
    s += "; and " + std::to_string(set.diverged.size() - shown) + " more";
  return s + ".";
}

// Adds `t` to the set, or the line saying why it is left out when it has no rows.
void keep_or_omit(TableSet& set, Table t, const std::string& why) {
  if (t.rows.empty())
    set.omitted.push_back(t.title + " left out: " + why);
  else
    set.tables.push_back(std::move(t));
}

Table empty_table(TableKind kind, const char* id, const std::string& title,
                  std::vector<std::string> keys) {
  Table t;
  t.kind = kind;
  t.id = id;
  t.title = title;
  t.key_names = std::move(keys);
  return t;
}

// A table of one condition by train maps (Tables 1, 2, 2b).
void add_by_maps(TableSet& set, const std::vector<int>& maps, const TableOptions& opt,
                 TableKind kind, const char* id, const char* title, const char* cond, bool lr) {
  Table t = empty_table(kind, id, title, {"Train maps"});
  t.show_lr = lr;
  for (int m : maps)
    if (has_condition(set, m, cond))
      t.rows.push_back({{std::to_string(m)}, compare_condition(set, m, cond, opt)});
  keep_or_omit(set, std::move(t), std::string("no run reports the \"") + cond + "\" condition.");
}

// The global condition by phase (Table 1b).
void add_phases(TableSet& set, const std::vector<int>& maps, const TableOptions& opt) {
  Table t = empty_table(TableKind::kPhases, "phases",
                        "Table 1b. Global target accuracy by phase (%)", {"Train maps", "Phase"});
  for (int m : maps)
    for (const std::string& ph : phase_names()) {
      const std::string key = phase_key("global", ph);
      if (has_condition(set, m, key))
        t.rows.push_back({{std::to_string(m), ph}, compare_condition(set, m, key, opt)});
    }
  keep_or_omit(set, std::move(t),
               "no run reports the global condition by phase (metrics of a build without "
               "phases).");
}

// A family of FAMILY-K-seen / -unseen conditions by maps, k and target (Tables 3, 3b, 4).
void add_by_k(TableSet& set, const std::vector<int>& maps, const TableOptions& opt, TableKind kind,
              const char* id, const char* title, const std::string& family) {
  Table t = empty_table(kind, id, title, {"Train maps", "k", "Target"});
  for (int m : maps)
    for (int k = 1; k <= 3; ++k)
      for (const char* seen : {"seen", "unseen"}) {
        const std::string cond = family + "-" + std::to_string(k) + "-" + seen;
        if (!has_condition(set, m, cond)) continue;
        t.rows.push_back({{std::to_string(m), std::to_string(k),
                           std::string(seen) == "seen" ? "seen" : "not seen"},
                          compare_condition(set, m, cond, opt)});
      }
  keep_or_omit(
      set, std::move(t),
      "no run reports the \"" + family + "-K-seen\" / \"" + family + "-K-unseen\" conditions.");
}

// The agent-S conditions by maps and test actor (Table 5).
void add_agents(TableSet& set, const std::vector<int>& maps, const TableOptions& opt) {
  Table t = empty_table(TableKind::kAgents, "agents",
                        "Table 5. Different test agents: target accuracy (%)",
                        {"Train maps", "Test actor sims"});
  const std::vector<long> sims = agent_sims(set);
  for (int m : maps)
    for (long s : sims) {
      const std::string cond = "agent-" + std::to_string(s);
      if (has_condition(set, m, cond))
        t.rows.push_back(
            {{std::to_string(m), std::to_string(s)}, compare_condition(set, m, cond, opt)});
    }
  keep_or_omit(set, std::move(t),
               "no run reports an \"agent-S\" condition (test trajectories from actors with S "
               "simulations per step).");
}

void build_set_tables(TableSet& set, const TableOptions& opt) {
  if (!set.diverged.empty()) set.omitted.push_back(diverged_line(set));
  const std::vector<int> maps = map_counts(set);
  add_by_maps(set, maps, opt, TableKind::kGlobal, "global", "Table 1. Global target accuracy (%)",
              "global", true);
  add_phases(set, maps, opt);
  add_by_maps(set, maps, opt, TableKind::kHidden, "hidden", "Table 2. Hidden-target accuracy (%)",
              "hidden", false);
  add_by_maps(set, maps, opt, TableKind::kHiddenHistory, "hidden-history",
              "Table 2b. Hidden target, whole-history reading: accuracy (%)", "hidden-history",
              false);
  add_by_k(set, maps, opt, TableKind::kNeglected, "neglected",
           "Table 3. Neglected (stood-on) distractors: target accuracy (%)", "neglected");
  add_by_k(set, maps, opt, TableKind::kViewed, "viewed",
           "Table 3b. Viewed distractors (the first release's neglected reading): target "
           "accuracy (%)",
           "viewed");
  add_by_k(set, maps, opt, TableKind::kAligned, "aligned",
           "Table 4. Aligned distractors: target accuracy (%)", "aligned");
  add_agents(set, maps, opt);
}

// --- rendering helpers -------------------------------------------------------------

struct Notes {
  bool sig = false, degenerate = false, undefined = false, paired = false, diverged = false;
  bool bound = false, no_bound = false;
};

Notes table_notes(const Table& t) {
  Notes n;
  for (const auto& r : t.rows) {
    n.bound |= r.cell.bound.has_value();
    n.no_bound |= !r.cell.bound.has_value();
    n.sig |= r.cell.significant;
    n.degenerate |= r.cell.test.degenerate;
    n.undefined |= !r.cell.test.p.has_value();
    n.paired |= r.cell.paired;
    n.diverged |= r.cell.bel_diverged + r.cell.nobel_diverged > 0;
  }
  return n;
}

std::vector<std::string> note_lines(const Notes& n, double alpha) {
  std::vector<std::string> out;
  const std::string test = n.paired ? "paired t-test by seed" : "Welch's t-test";
  out.push_back("Mean and sample variance over seeds (%, %^2); p: two-sided " + test +
                ", Bel against NoBel, each at its best learning rate.");
  if (n.sig) out.push_back("* p < " + fmt("%g", alpha) + ".");
  if (n.degenerate)
    out.push_back(
        "(z) zero variance in both groups: p is the limit, 1 for equal means, 0 otherwise.");
  if (n.undefined) out.push_back("n/a: fewer than 2 seeds (or pairs) in a group.");
  if (n.bound)
    out.push_back(
        "Bound: the reachable bound on the same samples (SPEC §4 `ceiling`: an observer that "
        "sees the whole trajectory so far, is not told whether the target came into view at "
        "the predicted step, and picks uniformly among the objects it cannot rule out; later "
        "and final steps counted as known), mean over the runs' placements: no observer of the "
        "input does better. Told bound: the same observer told the phase, which the input "
        "cannot show (out of reach). Read a net as \"mean / bound\".");
  if (n.no_bound)
    out.push_back(
        "Bound n/a: these runs' metrics carry no reachable bound (written by a build "
        "before it; run `tomsweep bound` on the test data for it).");
  if (n.diverged)
    out.push_back(
        "diverged: runs whose training loss became non-finite; shown in seeds, left out of "
        "every mean and test.");
  return out;
}

std::string seeds_text(const Cell& c) {
  std::string s = std::to_string(c.bel.n) + "/" + std::to_string(c.nobel.n);
  if (c.bel_diverged + c.nobel_diverged > 0)
    s += " (+" + std::to_string(c.bel_diverged) + "/" + std::to_string(c.nobel_diverged) +
         " diverged)";
  return s;
}

std::string lr_text(const std::optional<double>& lr) {
  return lr ? format_double(*lr) : "n/a";
}

std::optional<double> mean_of(const Summary& s) {
  if (s.n == 0) return std::nullopt;
  return s.mean;
}

std::string p_cell(const Cell& c) {
  std::string s = format_p(c.test);
  if (c.test.degenerate) s += " (z)";
  if (c.significant) s += " *";
  return s;
}

// Header and cells of a table as plain strings (Markdown and HTML share them).
std::vector<std::string> header_cells(const Table& t) {
  std::vector<std::string> h = t.key_names;
  for (const char* arch : {"Bel", "NoBel"}) {
    if (t.show_lr) h.push_back(std::string(arch) + " LR");
    h.push_back(std::string(arch) + " mean");
    h.push_back(std::string(arch) + " var");
  }
  h.insert(h.end(), {"Bound", "Told bound", "Bel - NoBel", "p", "seeds"});
  return h;
}

std::vector<std::string> row_cells(const Table& t, const TableRow& r) {
  std::vector<std::string> v = r.keys;
  const Cell& c = r.cell;
  if (t.show_lr) v.push_back(lr_text(c.bel_lr));
  v.push_back(format_percent(mean_of(c.bel)));
  v.push_back(format_percent(c.bel.variance));
  if (t.show_lr) v.push_back(lr_text(c.nobel_lr));
  v.push_back(format_percent(mean_of(c.nobel)));
  v.push_back(format_percent(c.nobel.variance));
  v.push_back(format_percent(c.bound));
  v.push_back(format_percent(c.bound_history));
  v.push_back(format_diff(c.diff));
  v.push_back(p_cell(c));
  v.push_back(seeds_text(c));
  return v;
}

std::string latex_escape(const std::string& s) {
  std::string out;
  for (char ch : s) {
    switch (ch) {
      case '\\':
        out += "\\textbackslash{}";
        break;
      case '&':
      case '%':
      case '$':
      case '#':
      case '_':
      case '{':
      case '}':
        out += '\\';
        out += ch;
        break;
      case '~':
        out += "\\textasciitilde{}";
        break;
      case '^':
        out += "\\textasciicircum{}";
        break;
      default:
        out += ch;
    }
  }
  return out;
}

std::string opt_num(const std::optional<double>& v) {
  return v ? format_double(*v) : "";
}

}  // namespace

std::string html_escape(const std::string& s) {
  std::string out;
  for (char ch : s) {
    switch (ch) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += ch;
    }
  }
  return out;
}

std::vector<int> map_counts(const TableSet& set) {
  std::set<int> m;
  for (const auto& r : set.runs) m.insert(r.maps);
  return std::vector<int>(m.begin(), m.end());
}

const BestLr* find_best_lr(const TableSet& set, int maps, const std::string& arch) {
  for (const auto& b : set.best_lr)
    if (b.maps == maps && b.arch == arch) return &b;
  return nullptr;
}

Cell compare_condition(const TableSet& set, int maps, const std::string& condition,
                       const TableOptions& opt) {
  Cell c;
  c.condition = condition;
  c.maps = maps;
  c.paired = opt.paired;
  std::vector<double> values[2];
  std::map<int, std::vector<double>> by_seed[2];
  std::vector<double> bounds, history;
  for (int a = 0; a < 2; ++a) {
    const BestLr* best = find_best_lr(set, maps, kArchs[a]);
    // Diverged runs at the chosen rate (at any rate if none converged).
    for (const auto& r : set.diverged)
      if (r.maps == maps && r.arch == kArchs[a] && (!best || r.lr == best->lr))
        ++(a == 0 ? c.bel_diverged : c.nobel_diverged);
    if (!best) continue;
    (a == 0 ? c.bel_lr : c.nobel_lr) = best->lr;
    for (const auto& r : set.runs) {
      if (r.maps != maps || r.arch != kArchs[a] || r.lr != best->lr) continue;
      auto it = r.accuracy.find(condition);
      if (it == r.accuracy.end()) continue;
      values[a].push_back(100.0 * it->second);
      by_seed[a][r.seed].push_back(100.0 * it->second);
      (a == 0 ? c.bel_jobs : c.nobel_jobs).push_back(r.job_id);
      // Bound: the reachable one (ceiling); the told whole-history one beside it.
      if (auto b = r.ceiling.find(condition); b != r.ceiling.end())
        bounds.push_back(100.0 * b->second);
      if (auto b = r.bound_history.find(condition); b != r.bound_history.end())
        history.push_back(100.0 * b->second);
    }
  }
  if (!bounds.empty()) c.bound = mean(bounds);
  if (!history.empty()) c.bound_history = mean(history);
  c.bel = summarize(values[0]);
  c.nobel = summarize(values[1]);
  if (c.bel.n > 0 && c.nobel.n > 0) c.diff = c.bel.mean - c.nobel.mean;
  if (opt.paired) {
    std::vector<std::pair<double, double>> pairs;
    bool duplicate = false;
    for (const auto& [seed, bel] : by_seed[0]) {
      auto it = by_seed[1].find(seed);
      if (it == by_seed[1].end()) continue;
      if (bel.size() != 1 || it->second.size() != 1) duplicate = true;
      pairs.emplace_back(bel.front(), it->second.front());
    }
    if (duplicate) {
      c.test.note = "a seed occurs more than once in a group: cannot pair";
    } else {
      c.test = paired_t_test(pairs);
    }
  } else {
    c.test = welch_t_test(values[0], values[1]);
  }
  c.significant = c.test.p.has_value() && *c.test.p < opt.alpha;
  return c;
}

std::vector<TableSet> build_tables(const std::vector<RunRecord>& records, const TableOptions& opt) {
  if (records.empty()) throw tom::InputError("no training runs to analyse");
  std::set<std::string> names;
  for (const auto& r : records)
    for (const auto& [k, v] : r.params)
      if (k != "arch" && k != "lr" && k != "maps" && k != "seed" && !opt.ignore_params.count(k))
        names.insert(k);
  auto value = [](const RunRecord& r, const std::string& k) {
    auto it = r.params.find(k);
    return it == r.params.end() ? std::string() : it->second;
  };
  std::vector<std::string> varying;
  for (const auto& n : names) {
    const std::string first = value(records.front(), n);
    for (const auto& r : records)
      if (value(r, n) != first) {
        varying.push_back(n);
        break;
      }
  }
  auto key_less = [](const std::vector<std::string>& a, const std::vector<std::string>& b) {
    return std::lexicographical_compare(a.begin(), a.end(), b.begin(), b.end(), value_less);
  };
  std::map<std::vector<std::string>, std::vector<RunRecord>, decltype(key_less)> groups(key_less);
  std::map<std::vector<std::string>, std::vector<RunRecord>, decltype(key_less)> diverged(key_less);
  for (const auto& r : records) {
    std::vector<std::string> key;
    for (const auto& n : varying) key.push_back(value(r, n));
    (r.diverged.empty() ? groups : diverged)[key].push_back(r);
  }
  for (const auto& [key, runs] : diverged) groups[key];  // a set may hold only diverged runs

  std::vector<TableSet> sets;
  for (auto& [key, runs] : groups) {
    TableSet set;
    for (size_t i = 0; i < varying.size(); ++i) {
      set.axes[varying[i]] = key[i];
      set.label += (i ? ", " : "") + varying[i] + "=" + (key[i].empty() ? "(unset)" : key[i]);
    }
    set.runs = std::move(runs);
    if (auto d = diverged.find(key); d != diverged.end()) set.diverged = d->second;
    // Best learning rate per (maps, arch): highest mean validation accuracy over seeds.
    std::map<std::pair<int, std::string>, std::map<double, std::vector<double>>> val;
    for (const auto& r : set.runs) val[{r.maps, r.arch}][r.lr].push_back(r.val_accuracy);
    for (const auto& [ma, by_lr] : val) {
      BestLr b;
      b.maps = ma.first;
      b.arch = ma.second;
      bool first = true;
      for (const auto& [lr, v] : by_lr) {  // ascending lr, so ties keep the smaller rate
        const double m = mean(v);
        b.candidates.push_back({lr, m, static_cast<int>(v.size())});
        if (first || m > b.mean_val_accuracy) {
          b.lr = lr;
          b.mean_val_accuracy = m;
          b.seeds = static_cast<int>(v.size());
          first = false;
        }
      }
      set.best_lr.push_back(std::move(b));
    }
    build_set_tables(set, opt);
    sets.push_back(std::move(set));
  }
  return sets;
}

std::string format_percent(const std::optional<double>& v) {
  return v ? fmt("%.2f", *v) : "n/a";
}

std::string format_diff(const std::optional<double>& v) {
  if (!v) return "n/a";
  std::string s = fmt("%+.2f", *v);
  return s == "-0.00" ? "+0.00" : s;
}

std::string format_p(const TestResult& t) {
  if (!t.p) return "n/a";
  if (t.degenerate) return *t.p == 0.0 ? "0" : "1";
  if (*t.p < 0.001) return "<0.001";
  return fmt("%.3f", *t.p);
}

std::string render_markdown(const std::vector<TableSet>& sets, const TableOptions& opt) {
  std::ostringstream out;
  for (const auto& set : sets) {
    out << "## Results" << (set.label.empty() ? "" : " for " + set.label) << "\n\n";
    for (const auto& t : set.tables) {
      out << "### " << t.title << "\n\n";
      std::vector<std::vector<std::string>> grid = {header_cells(t)};
      for (const auto& r : t.rows) grid.push_back(row_cells(t, r));
      std::vector<size_t> width(grid[0].size(), 3);
      for (const auto& row : grid)
        for (size_t i = 0; i < row.size(); ++i) width[i] = std::max(width[i], row[i].size());
      auto line = [&](const std::vector<std::string>& row) {
        out << "|";
        for (size_t i = 0; i < row.size(); ++i) {
          const std::string pad(width[i] - row[i].size(), ' ');
          if (i < t.key_names.size())
            out << " " << row[i] << pad << " |";
          else
            out << " " << pad << row[i] << " |";
        }
        out << "\n";
      };
      line(grid[0]);
      out << "|";
      for (size_t i = 0; i < width.size(); ++i)  // keys left-aligned, numbers right-aligned
        out << " " << std::string(width[i] - 1, '-') << (i < t.key_names.size() ? "-" : ":")
            << " |";
      out << "\n";
      for (size_t i = 1; i < grid.size(); ++i) line(grid[i]);
      out << "\n";
      for (const auto& n : note_lines(table_notes(t), opt.alpha)) out << n << "\n";
      out << "\n";
    }
    for (const auto& o : set.omitted) out << o << "\n";
    if (!set.omitted.empty()) out << "\n";
  }
  return out.str();
}

std::string render_tables_csv(const std::vector<TableSet>& sets) {
  std::ostringstream out;
  out << "set,table,condition,phase,maps,k,target,test_actor_sims,bel_lr,bel_n,bel_mean,"
         "bel_var,nobel_lr,nobel_n,nobel_mean,nobel_var,ceiling,told_bound,diff,test,t,df,p,"
         "significant,degenerate\n";
  for (const auto& set : sets)
    for (const auto& t : set.tables)
      for (const auto& r : t.rows) {
        const Cell& c = r.cell;
        std::string k, target, sims;
        if (t.kind == TableKind::kNeglected || t.kind == TableKind::kAligned ||
            t.kind == TableKind::kViewed) {
          k = r.keys[1];
          target = r.keys[2];
        } else if (t.kind == TableKind::kAgents) {
          sims = r.keys[1];
        }
        const auto [condition, phase] = split_key(c.condition);
        std::vector<std::string> f = {set.label,
                                      t.id,
                                      condition,
                                      phase,
                                      std::to_string(c.maps),
                                      k,
                                      target,
                                      sims,
                                      opt_num(c.bel_lr),
                                      std::to_string(c.bel.n),
                                      opt_num(mean_of(c.bel)),
                                      opt_num(c.bel.variance),
                                      opt_num(c.nobel_lr),
                                      std::to_string(c.nobel.n),
                                      opt_num(mean_of(c.nobel)),
                                      opt_num(c.nobel.variance),
                                      opt_num(c.bound),
                                      opt_num(c.bound_history),
                                      opt_num(c.diff),
                                      c.paired ? "paired" : "welch",
                                      opt_num(c.test.t),
                                      opt_num(c.test.df),
                                      opt_num(c.test.p),
                                      c.significant ? "true" : "false",
                                      c.test.degenerate ? "true" : "false"};
        write_csv_row(out, f);
      }
  return out.str();
}

std::string render_latex(const std::vector<TableSet>& sets, const TableOptions& opt) {
  std::ostringstream out;
  out << "% Generated by tomsweep report. Needs \\usepackage{booktabs}.\n";
  int set_index = 0;
  for (const auto& set : sets) {
    ++set_index;
    if (!set.label.empty()) out << "\n% Table set: " << set.label << "\n";
    for (const auto& t : set.tables) {
      const int per_arch = t.show_lr ? 3 : 2;
      const size_t nk = t.key_names.size();
      std::string spec = std::string(nk, 'r');
      spec += " " + std::string(per_arch, 'r') + " " + std::string(per_arch, 'r') + " rr rr";
      const Notes notes = table_notes(t);
      std::string caption = t.title.substr(t.title.find('.') + 2);  // drop "Table N. "
      caption = latex_escape(caption);
      if (!set.label.empty()) caption += ", " + latex_escape(set.label);
      caption += ". Mean and sample variance (\\%$^2$) over seeds, $p$ of a two-sided ";
      caption += notes.paired ? "paired $t$-test by seed" : "Welch $t$-test";
      caption += t.show_lr ? "; each architecture at its best learning rate"
                           : "; each architecture at its learning rate of Table~1";
      caption += ". Bold: $p<" + fmt("%g", opt.alpha) + "$.";
      if (notes.degenerate) caption += " $^\\ddagger$zero variance in both groups.";
      caption += notes.bound
                     ? " Bound: the reachable bound on the same samples (reach.: whole history, "
                       "not told the phase; told: told it, out of reach), mean over the runs' "
                       "placements."
                     : "";
      if (notes.no_bound) caption += " --: no bound in these runs' metrics.";
      out << "\n\\begin{table}[ht]\n  \\centering\n  \\caption{" << caption << "}\n";
      out << "  \\label{tab:" << t.id << (sets.size() > 1 ? "-" + std::to_string(set_index) : "")
          << "}\n";
      out << "  \\begin{tabular}{" << spec << "}\n    \\toprule\n    ";
      for (size_t i = 0; i < nk; ++i) out << "& ";
      out << "\\multicolumn{" << per_arch << "}{c}{Bel} & \\multicolumn{" << per_arch
          << "}{c}{NoBel} & \\multicolumn{2}{c}{Bound} & & \\\\\n";
      out << "    \\cmidrule(lr){" << nk + 1 << "-" << nk + per_arch << "} \\cmidrule(lr){"
          << nk + per_arch + 1 << "-" << nk + 2 * per_arch << "} \\cmidrule(lr){"
          << nk + 2 * per_arch + 1 << "-" << nk + 2 * per_arch + 2 << "}\n    ";
      for (size_t i = 0; i < nk; ++i) out << latex_escape(t.key_names[i]) << " & ";
      for (int a = 0; a < 2; ++a) out << (t.show_lr ? "LR & " : "") << "Mean & Var & ";
      out << "Reach. & Told & Diff & $p$ \\\\\n    \\midrule\n";
      std::string prev_maps;
      for (const auto& r : t.rows) {
        const Cell& c = r.cell;
        if (nk > 1 && !prev_maps.empty() && r.keys[0] != prev_maps) out << "    \\midrule\n";
        out << "   ";
        for (size_t i = 0; i < nk; ++i) {
          // Repeated leading keys are left blank, as in the paper's grouped rows.
          const bool repeat = i == 0 && nk > 1 && r.keys[0] == prev_maps;
          out << " " << (repeat ? "" : latex_escape(r.keys[i])) << " &";
        }
        auto num = [](const std::string& s) { return s == "n/a" ? std::string("--") : s; };
        auto add = [&](const std::optional<double>& lr, const Summary& s,
                       const std::optional<double>& var) {
          if (t.show_lr) out << " " << (lr ? format_double(*lr) : "--") << " &";
          out << " " << num(format_percent(mean_of(s))) << " & " << num(format_percent(var))
              << " &";
        };
        add(c.bel_lr, c.bel, c.bel.variance);
        add(c.nobel_lr, c.nobel, c.nobel.variance);
        out << " " << num(format_percent(c.bound)) << " & " << num(format_percent(c.bound_history))
            << " &";
        std::string d = num(format_diff(c.diff));
        std::string p = format_p(c.test);
        p = p == "n/a" ? "--" : (p == "<0.001" ? "$<$0.001" : p);
        if (c.test.degenerate) p += "$^\\ddagger$";
        if (c.significant) {
          d = "\\textbf{" + d + "}";
          p = "\\textbf{" + p + "}";
        }
        out << " " << d << " & " << p << " \\\\\n";
        prev_maps = r.keys[0];
      }
      out << "    \\bottomrule\n  \\end{tabular}\n\\end{table}\n";
    }
    for (const auto& o : set.omitted) out << "% " << o << "\n";
  }
  return out.str();
}

std::string render_html_tables(const std::vector<TableSet>& sets, const TableOptions& opt) {
  std::ostringstream out;
  for (const auto& set : sets) {
    out << "<section class=\"set\">\n<h2>Results"
        << (set.label.empty() ? "" : " for " + html_escape(set.label)) << "</h2>\n";
    for (const auto& t : set.tables) {
      out << "<h3>" << html_escape(t.title) << "</h3>\n<table class=\"results\" id=\"table-" << t.id
          << "\">\n<thead>\n<tr>";
      const int per_arch = t.show_lr ? 3 : 2;
      for (const auto& k : t.key_names) out << "<th rowspan=\"2\">" << html_escape(k) << "</th>";
      out << "<th colspan=\"" << per_arch << "\">Bel</th><th colspan=\"" << per_arch
          << "\">NoBel</th><th colspan=\"2\">Bound</th><th rowspan=\"2\">Bel &minus; "
             "NoBel</th><th rowspan=\"2\">p</th>"
          << "<th rowspan=\"2\">seeds</th></tr>\n<tr>";
      for (int a = 0; a < 2; ++a)
        out << (t.show_lr ? "<th>LR</th>" : "") << "<th>mean</th><th>var</th>";
      out << "<th>reachable</th><th>told</th></tr>\n</thead>\n<tbody>\n";
      for (const auto& r : t.rows) {
        const std::vector<std::string> cells = row_cells(t, r);
        out << "<tr" << (r.cell.significant ? " class=\"sig\"" : "") << ">";
        for (size_t i = 0; i < cells.size(); ++i) {
          const bool key = i < t.key_names.size();
          out << (key ? "<th scope=\"row\">" : "<td>") << html_escape(cells[i])
              << (key ? "</th>" : "</td>");
        }
        out << "</tr>\n";
      }
      out << "</tbody>\n</table>\n";
      for (const auto& n : note_lines(table_notes(t), opt.alpha))
        out << "<p class=\"note\">" << html_escape(n) << "</p>\n";
    }
    for (const auto& o : set.omitted) out << "<p class=\"omitted\">" << html_escape(o) << "</p>\n";
    out << "</section>\n";
  }
  return out.str();
}

}  // namespace tom::coord
