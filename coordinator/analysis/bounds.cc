#include "coordinator/analysis/bounds.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "coordinator/analysis/results.h"
#include "coordinator/analysis/stats.h"
#include "coordinator/analysis/tables.h"
#include "sim/base/error.h"

namespace tom::coord {
namespace {

using nlohmann::json;

// The means an observer_bound entry may hold: the SPEC bound of the window and of the
// history observer (always), the phase-agnostic window observer, the ceiling and the
// motion observer.
const char* const kMeans[] = {"bound", "bound_history", "bound_agnostic", "ceiling", "motion"};

// Drops the undefined means of an entry without samples and marks it empty.
void mark_empty(json& e, const std::string& path) {
  if (!e.is_object() || !e.contains("samples") || !e["samples"].is_number_integer())
    throw std::invalid_argument("bound_payload: " + path + " lacks an integer 'samples'");
  if (e["samples"].get<long>() > 0) return;
  for (const char* k : kMeans) e.erase(k);
  e["empty"] = true;
}

[[noreturn]] void bad(const std::string& path, const std::string& what) {
  throw InputError("bound result: " + path + ": " + what);
}

void no_null(const json& j, const std::string& path) {
  if (j.is_null()) bad(path, "null where a value belongs");
  if (j.is_object())
    for (auto it = j.begin(); it != j.end(); ++it) no_null(it.value(), path + "." + it.key());
  if (j.is_array())
    for (size_t i = 0; i < j.size(); ++i) no_null(j[i], path + "[" + std::to_string(i) + "]");
}

long count(const json& e, const char* key, const std::string& path) {
  auto it = e.find(key);
  if (it == e.end()) bad(path + "." + key, "missing");
  if (!it->is_number_integer() || it->get<long>() < 0)
    bad(path + "." + key, "expected a count >= 0");
  return it->get<long>();
}

void check_entry(const json& e, const std::string& path, bool condition) {
  if (!e.is_object()) bad(path, "not an object");
  const long n = count(e, "samples", path);
  if (condition) count(e, "skipped", path);
  for (const char* k : kMeans) {
    auto it = e.find(k);
    if (n == 0) {
      if (it != e.end()) bad(path + "." + k, "a mean over no samples");
      continue;
    }
    if (it == e.end()) {
      if (k == kMeans[0] || k == kMeans[1]) bad(path + "." + k, "missing");
      continue;  // bound_agnostic, ceiling, motion: builds before them wrote none
    }
    if (!it->is_number() || !(it->get<double>() >= 0.0 && it->get<double>() <= 1.0))
      bad(path + "." + k, "expected a share in [0, 1]");
  }
  if (n == 0 && !e.value("empty", false)) bad(path, "no samples but not marked \"empty\": true");
}

std::string value_text(const json& v) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_number_float()) return format_double(v.get<double>());
  return v.dump();
}

std::string point_label(const json& point) {
  std::string s;
  for (auto it = point.begin(); it != point.end(); ++it)
    s += (s.empty() ? "" : ", ") + it.key() + "=" + value_text(it.value());
  return s.empty() ? "defaults" : s;
}

Spread spread(const std::vector<double>& v) {
  Spread s;
  s.n = static_cast<int>(v.size());
  if (v.empty()) return s;
  s.mean = mean(v);
  if (auto var = sample_variance(v)) s.sd = std::sqrt(*var);
  return s;
}

// The columns of the Markdown table: (key, history observer?, header).
struct Column {
  std::string key;
  int observer;  // 0 window, 1 history, 2 agnostic, 3 ceiling
  std::string header;
};

const std::map<std::string, Spread>& of(const WorldRow& r, int observer) {
  return observer == 0   ? r.bound
         : observer == 1 ? r.bound_history
         : observer == 2 ? r.bound_agnostic
                         : r.ceiling;
}

std::vector<Column> main_columns(const std::vector<WorldRow>& rows) {
  static const std::vector<Column> all = {
      {"global", 0, "global"},
      {"global", 1, "global (history)"},
      {"global", 3, "global ceiling"},
      {"global@unseen", 0, "unseen"},
      {"global@unseen", 1, "unseen (history)"},
      {"global@sighting", 0, "sighting"},
      {"global@sighting", 1, "sighting (history)"},
      {"global@sighting", 3, "sighting ceiling"},
      {"hidden", 0, "hidden"},
      {"neglected-3-unseen", 0, "neglected-3 unseen"},
      {"aligned-3-seen", 0, "aligned-3 seen"},
      {"aligned-3-unseen", 0, "aligned-3 unseen"},
  };
  std::vector<Column> out;
  for (const Column& c : all)
    for (const WorldRow& r : rows)
      if (of(r, c.observer).count(c.key)) {
        out.push_back(c);
        break;
      }
  return out;
}

std::vector<std::string> row_text(const WorldRow& r, const std::vector<Column>& cols) {
  char samples[32];
  std::snprintf(samples, sizeof samples, "%.0f", r.samples);
  std::vector<std::string> v = {r.label, std::to_string(r.window), r.include_final ? "yes" : "no",
                                std::to_string(r.map_sets), samples};
  for (const Column& c : cols) {
    const auto& m = of(r, c.observer);
    auto it = m.find(c.key);
    v.push_back(it == m.end() ? "n/a" : format_spread(it->second));
  }
  return v;
}

std::vector<std::string> header_text(const std::vector<Column>& cols) {
  std::vector<std::string> h = {"World point", "window", "final", "map sets", "samples"};
  for (const Column& c : cols) h.push_back(c.header);
  return h;
}

const char* const kNote =
    "Ideal-observer bound (%, SPEC §4): mean ± s.d. over the test map sets (placement seeds "
    "averaged within a map set first); samples: global samples per map set. Each observer "
    "picks uniformly among the objects its input cannot rule out. The window observer (the "
    "last `window` steps) and the history observer (the whole trajectory so far) are told "
    "the phase (phase-oracle); the ceiling is the history observer not told the phase, the "
    "upper bound for any network over global (docs/fidelity.md). Before and at the sighting "
    "the phase-oracle bound is the exact Bayes optimum only when detection = 1 (with "
    "detection < 1 it is the accuracy of that exclusion rule); after the sighting the target "
    "counts as known (100%).";

}  // namespace

json bound_payload(const std::vector<json>& per_seed) {
  json out = json::array();
  for (size_t i = 0; i < per_seed.size(); ++i) {
    json b = per_seed[i];
    const std::string path = "bounds[" + std::to_string(i) + "]";
    if (!b.is_object() || !b.contains("conditions") || !b["conditions"].is_object())
      throw std::invalid_argument("bound_payload: " + path + " lacks 'conditions'");
    for (auto it = b["conditions"].begin(); it != b["conditions"].end(); ++it) {
      mark_empty(it.value(), path + ".conditions." + it.key());
      if (it.value().contains("phases") && it.value()["phases"].is_object())
        for (auto p = it.value()["phases"].begin(); p != it.value()["phases"].end(); ++p)
          mark_empty(p.value(), path + ".conditions." + it.key() + ".phases." + p.key());
    }
    out.push_back(std::move(b));
  }
  return json{{"bounds", out}};
}

void check_bound_payload(const json& payload) {
  if (!payload.is_object()) bad("(payload)", "not an object");
  no_null(payload, "(payload)");
  auto it = payload.find("bounds");
  if (it == payload.end() || !it->is_array() || it->empty())
    bad("bounds", "expected a non-empty array");
  for (size_t i = 0; i < it->size(); ++i) {
    const json& b = (*it)[i];
    const std::string path = "bounds[" + std::to_string(i) + "]";
    if (!b.is_object()) bad(path, "not an object");
    count(b, "seed", path);
    count(b, "window", path);
    auto c = b.find("conditions");
    if (c == b.end() || !c->is_object()) bad(path + ".conditions", "expected an object");
    for (auto e = c->begin(); e != c->end(); ++e) {
      const std::string cpath = path + ".conditions." + e.key();
      check_entry(e.value(), cpath, true);
      auto ph = e.value().find("phases");
      if (ph == e.value().end()) continue;
      if (!ph->is_object()) bad(cpath + ".phases", "not an object");
      for (auto p = ph->begin(); p != ph->end(); ++p)
        check_entry(p.value(), cpath + ".phases." + p.key(), false);
    }
  }
}

std::vector<BoundRecord> bound_records_from(const std::string& job_id, const json& descriptor,
                                            const json& payload) {
  try {
    check_bound_payload(payload);
  } catch (const InputError& e) {
    throw InputError("job " + job_id + ": " + e.what());
  }
  std::vector<BoundRecord> out;
  try {
    for (const json& b : payload.at("bounds")) {
      BoundRecord r;
      r.job_id = job_id;
      r.point = descriptor.value("point", json::object());
      r.map_set = descriptor.value("map_set", 0);
      r.window = b.at("window").get<int>();
      r.include_final = b.value("include_final", descriptor.value("include_final", true));
      r.distractors = b.value("distractors", descriptor.value("distractors", std::string()));
      r.min_history = b.value("min_history", descriptor.value("min_history", 0));
      r.seed = b.at("seed").get<uint64_t>();
      r.mean_steps = b.value("mean_steps", 0.0);
      for (auto c = b.at("conditions").begin(); c != b.at("conditions").end(); ++c) {
        auto take = [&](const std::string& key, const json& e) {
          r.samples[key] = e.at("samples").get<long>();
          if (e.at("samples").get<long>() == 0) return;
          r.bound[key] = e.at("bound").get<double>();
          r.bound_history[key] = e.at("bound_history").get<double>();
          if (e.contains("bound_agnostic"))
            r.bound_agnostic[key] = e.at("bound_agnostic").get<double>();
          if (e.contains("ceiling")) r.ceiling[key] = e.at("ceiling").get<double>();
        };
        take(c.key(), c.value());
        if (c.value().contains("phases"))
          for (auto p = c.value()["phases"].begin(); p != c.value()["phases"].end(); ++p)
            take(phase_key(c.key(), p.key()), p.value());
      }
      out.push_back(std::move(r));
    }
  } catch (const json::exception& e) {
    throw InputError("job " + job_id + ": malformed bound result: " + e.what());
  }
  return out;
}

std::vector<WorldRow> build_world_table(const std::vector<BoundRecord>& records) {
  // Group by (point, bound settings) in order of first appearance; within a row, by map set.
  std::vector<std::string> order;
  std::map<std::string, std::vector<const BoundRecord*>> groups;
  for (const BoundRecord& r : records) {
    const std::string key = r.point.dump() + "|" + std::to_string(r.window) + "|" +
                            (r.include_final ? "1" : "0") + "|" + r.distractors + "|" +
                            std::to_string(r.min_history);
    if (!groups.count(key)) order.push_back(key);
    groups[key].push_back(&r);
  }
  std::vector<WorldRow> rows;
  for (const std::string& key : order) {
    const auto& g = groups.at(key);
    WorldRow row;
    const BoundRecord& first = *g.front();
    row.point = first.point;
    row.label = point_label(first.point);
    row.window = first.window;
    row.include_final = first.include_final;
    row.distractors = first.distractors;
    row.min_history = first.min_history;
    // key -> map set -> values over placement seeds
    std::map<std::string, std::map<int, std::vector<double>>> b, h, ag, ce;
    std::map<int, std::vector<double>> samples, steps;
    std::map<std::string, std::map<int, std::vector<double>>> phases;
    for (const BoundRecord* r : g) {
      steps[r->map_set].push_back(r->mean_steps);
      for (const char* ph : {"unseen", "sighting", "later", "final"}) {
        auto p = r->samples.find(std::string("global@") + ph);
        if (p != r->samples.end()) phases[ph][r->map_set].push_back(static_cast<double>(p->second));
      }
      for (const auto& [k, v] : r->bound) b[k][r->map_set].push_back(100.0 * v);
      for (const auto& [k, v] : r->bound_history) h[k][r->map_set].push_back(100.0 * v);
      for (const auto& [k, v] : r->bound_agnostic) ag[k][r->map_set].push_back(100.0 * v);
      for (const auto& [k, v] : r->ceiling) ce[k][r->map_set].push_back(100.0 * v);
      auto s = r->samples.find("global");
      if (s != r->samples.end()) samples[r->map_set].push_back(static_cast<double>(s->second));
    }
    std::set<int> sets;
    for (const BoundRecord* r : g) sets.insert(r->map_set);
    row.map_sets = static_cast<int>(sets.size());
    auto collapse = [](const std::map<int, std::vector<double>>& by_set) {
      std::vector<double> v;
      for (const auto& [set, xs] : by_set) v.push_back(mean(xs));
      return spread(v);
    };
    for (const auto& [k, by_set] : b) row.bound[k] = collapse(by_set);
    for (const auto& [k, by_set] : h) row.bound_history[k] = collapse(by_set);
    for (const auto& [k, by_set] : ag) row.bound_agnostic[k] = collapse(by_set);
    for (const auto& [k, by_set] : ce) row.ceiling[k] = collapse(by_set);
    if (!samples.empty()) row.samples = collapse(samples).mean;
    row.mean_steps = collapse(steps).mean;
    for (const auto& [ph, by_set] : phases) row.phase_samples[ph] = collapse(by_set).mean;
    rows.push_back(std::move(row));
  }
  return rows;
}

std::string format_spread(const Spread& s) {
  if (s.n == 0) return "n/a";
  char buf[64];
  if (s.sd)
    std::snprintf(buf, sizeof buf, "%.2f ± %.2f", s.mean, *s.sd);
  else
    std::snprintf(buf, sizeof buf, "%.2f", s.mean);
  return buf;
}

std::string render_world_markdown(const std::vector<WorldRow>& rows) {
  if (rows.empty()) return "";
  const std::vector<Column> cols = main_columns(rows);
  std::vector<std::vector<std::string>> grid = {header_text(cols)};
  for (const WorldRow& r : rows) grid.push_back(row_text(r, cols));
  std::vector<size_t> width(grid[0].size(), 3);
  auto len = [](const std::string& s) {  // display width: "±" is 2 bytes, one column
    size_t n = 0;
    for (unsigned char ch : s) n += (ch & 0xC0) != 0x80;
    return n;
  };
  for (const auto& row : grid)
    for (size_t i = 0; i < row.size(); ++i) width[i] = std::max(width[i], len(row[i]));
  std::ostringstream out;
  out << "## World sweep: ideal-observer bound\n\n";
  auto line = [&](const std::vector<std::string>& row) {
    out << "|";
    for (size_t i = 0; i < row.size(); ++i) {
      const std::string pad(width[i] - len(row[i]), ' ');
      out << " " << (i == 0 ? row[i] + pad : pad + row[i]) << " |";
    }
    out << "\n";
  };
  line(grid[0]);
  out << "|";
  for (size_t i = 0; i < width.size(); ++i)
    out << " " << std::string(width[i] - 1, '-') << (i == 0 ? "-" : ":") << " |";
  out << "\n";
  for (size_t i = 1; i < grid.size(); ++i) line(grid[i]);
  out << "\n" << kNote << " Every condition and phase of every observer: world.csv.\n\n";
  return out.str();
}

std::string render_world_csv(const std::vector<WorldRow>& rows) {
  std::ostringstream out;
  out << "label,point,window,include_final,distractors,min_history,condition,phase,observer,"
         "mean,sd,map_sets,samples\n";
  auto quote = [](const std::string& s) {
    if (s.find_first_of(",\"\n") == std::string::npos) return s;
    std::string q = "\"";
    for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
    return q + "\"";
  };
  for (const WorldRow& r : rows) {
    std::set<std::string, bool (*)(const std::string&, const std::string&)> keys(&condition_less);
    for (const auto& [k, v] : r.bound) keys.insert(k);
    for (const auto& [k, v] : r.bound_history) keys.insert(k);
    for (const std::string& k : keys)
      for (int obs = 0; obs < 4; ++obs) {
        static const char* const names[4] = {"window", "history", "agnostic", "ceiling"};
        const auto& m = obs == 0   ? r.bound
                        : obs == 1 ? r.bound_history
                        : obs == 2 ? r.bound_agnostic
                                   : r.ceiling;
        auto it = m.find(k);
        if (it == m.end()) continue;
        const auto [cond, phase] = split_key(k);
        out << quote(r.label) << "," << quote(r.point.dump()) << "," << r.window << ","
            << (r.include_final ? "true" : "false") << "," << r.distractors << "," << r.min_history
            << "," << cond << "," << phase << "," << names[obs] << ","
            << format_double(it->second.mean) << ","
            << (it->second.sd ? format_double(*it->second.sd) : "") << "," << it->second.n << ","
            << format_double(r.samples) << "\n";
      }
  }
  return out.str();
}

std::string render_world_html(const std::vector<WorldRow>& rows) {
  if (rows.empty()) return "";
  const std::vector<Column> cols = main_columns(rows);
  std::ostringstream out;
  out << "<section class=\"set\">\n<h2>World sweep: ideal-observer bound</h2>\n"
      << "<table class=\"results\" id=\"table-world\">\n<thead>\n<tr>";
  for (const std::string& h : header_text(cols)) out << "<th>" << html_escape(h) << "</th>";
  out << "</tr>\n</thead>\n<tbody>\n";
  for (const WorldRow& r : rows) {
    const std::vector<std::string> cells = row_text(r, cols);
    out << "<tr>";
    for (size_t i = 0; i < cells.size(); ++i)
      out << (i == 0 ? "<th scope=\"row\">" : "<td>") << html_escape(cells[i])
          << (i == 0 ? "</th>" : "</td>");
    out << "</tr>\n";
  }
  out << "</tbody>\n</table>\n<p class=\"note\">" << html_escape(kNote)
      << " Every condition and phase of every observer: <a href=\"world.csv\">world.csv</a>."
      << "</p>\n</section>\n";
  return out.str();
}

}  // namespace tom::coord
