// Parses a campaign file's sections into a Campaign (class Parser).
#include "coordinator/campaign/campaign_parser.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <optional>
#include <sstream>

#include "coordinator/campaign/adaptive_spec.h"
#include "coordinator/campaign/jobs.h"
#include "sim/base/error.h"
#include "sim/dataset.h"
#include "sim/settings.h"
#include "sps/api.h"
#include "sps/placement.h"

namespace tom::coord::campaign_detail {

void Parser::parse_section(const toml::table& root, const char* name, json& out) {
  const toml::table* t = section(root, name);
  if (!t) return;
  section_lines_[name] = t->source().begin.line;
  for (auto&& [k, v] : *t) {
    const std::string key = std::string(name) + "." + std::string(k.str());
    const Setting* s = find_setting(name, std::string(k.str()));
    if (const auto now = renamed(std::string(k.str())); !s && now)
      fail(k.source().begin.line, key, *now);
    if (!s)
      fail(k.source().begin.line, key, "unknown key (known: " + join(setting_names(name)) + ")");
    out[std::string(k.str())] = setting_value(*s, v, key);
    lines_[s->name] = v.source().begin.line;
  }
}

void Parser::parse_grid(const toml::table& root, Campaign& c) {
  const toml::table* g = section(root, "grid");
  if (!g && !c.bound.present)
    fail(1, "grid",
         "required table [grid] is missing (a campaign needs training axes in [grid], or a "
         "[bound] table for a world sweep)");
  if (!g) return;  // a world sweep at the defaults
  grid_line_ = g->source().begin.line;
  bool seen_maps = false, seen_lr = false, seen_seed = false, seen_arch = false;
  for (auto&& [k, v] : *g) {
    const std::string name(k.str());
    const std::string key = "grid." + name;
    std::vector<std::pair<json, uint32_t>> values;
    if (name == "maps") {
      values = axis(v, key, Kind::kInt, 1, 1e6, false, {});
      for (auto& [x, line] : values) c.maps.push_back(x.get<int>());
      seen_maps = true;
    } else if (name == "lr") {
      // (0, 1], and no rate so small (e.g. subnormal) that it trains nothing.
      values = axis(v, key, Kind::kFloat, 0, 1, true, {});
      for (auto& [x, line] : values) {
        if (x.get<double>() < 1e-12)
          fail(line, key, "must be >= 1e-12 (a smaller rate trains nothing), got " + x.dump());
        c.lr.push_back(x.get<double>());
      }
      seen_lr = true;
    } else if (name == "seed") {
      // The tables keep a seed as a 32-bit int (RunRecord): refuse what they would.
      values = axis(v, key, Kind::kInt, 0, 2147483647, false, {});
      for (auto& [x, line] : values) c.seeds.push_back(x.get<uint64_t>());
      seen_seed = true;
    } else if (name == "arch") {
      values = axis(v, key, Kind::kString, 0, 0, false, {"bel", "nobel"});
      for (auto& [x, line] : values) c.archs.push_back(x.get<std::string>());
      seen_arch = true;
    } else if (name == "test_agents") {
      values = axis(v, key, Kind::kInt, 1, 1e7, false, {});
      c.test_agents.clear();
      for (auto& [x, line] : values) c.test_agents.push_back(x.get<int>());
    } else {
      const Setting* s = find_setting(name);
      if (const auto now = renamed(name); !s && now) fail(k.source().begin.line, key, *now);
      if (!s)
        fail(k.source().begin.line, key,
             "unknown grid axis (known: maps, lr, seed, arch, test_agents, or a setting of "
             "[planner], [map], [view] or [training])");
      if (s->type == Kind::kIntList)
        fail(k.source().begin.line, key, "an array-valued setting cannot be a grid axis");
      const json& base = s->section == std::string("training")  ? c.training
                         : s->section == std::string("planner") ? c.planner
                         : s->section == std::string("map")     ? c.map
                                                                : c.view;
      if (lines_.count(name) && base.contains(name))
        fail(k.source().begin.line, key,
             std::string("also set in [") + s->section + "] on line " +
                 std::to_string(lines_.at(name)) + "; set it in one place");
      values = axis(v, key, s->type, s->lo, s->hi, s->lo_open, s->choices);
      auto& dst = c.axes[name];
      for (auto& [x, line] : values) {
        check_trainer_float(*s, x, line, key);
        dst.push_back(x);
      }
    }
    auto& lines = axis_value_lines_[name];
    for (auto& [x, line] : values) lines.push_back(line);
  }
  if (!seen_maps && !seen_lr && !seen_seed && !seen_arch) {
    // No training axis: a world sweep, which needs a [bound] table.
    if (!c.bound.present)
      fail(grid_line_, "grid",
           "the campaign asks for neither training (grid.maps, grid.lr, grid.seed, grid.arch) "
           "nor bounds (a [bound] table)");
    return;
  }
  if (!seen_maps) fail(grid_line_, "grid.maps", "required grid axis is missing");
  if (!seen_lr) fail(grid_line_, "grid.lr", "required grid axis is missing");
  if (!seen_seed) fail(grid_line_, "grid.seed", "required grid axis is missing");
  if (!seen_arch) fail(grid_line_, "grid.arch", "required grid axis is missing");
}

// A [bound] value that may be one scalar or a list (an axis of the bound jobs).
void Parser::parse_bound(const toml::table& root, Campaign& c) {
  const toml::table* t = section(root, "bound");
  if (!t) return;
  Campaign::Bound& b = c.bound;
  b.present = true;
  section_lines_["bound"] = t->source().begin.line;
  std::vector<std::string> known = {"window",     "include_final", "distractors", "min_history",
                                    "placements", "map_sets",      "conditions",  "vary"};
  for (const std::string& r : sps::reading_keys()) known.push_back(r);
  known.push_back("combinations");
  auto list = [&](const toml::node& v, const std::string& key, Kind kind, double lo, double hi,
                  const std::vector<std::string>& choices) {
    std::vector<json> out;
    if (v.is_array()) {
      for (auto& [x, line] : axis(v, key, kind, lo, hi, false, choices)) out.push_back(x);
    } else {
      out.push_back(scalar(v, key, kind, lo, hi, false, choices));
    }
    return out;
  };
  for (auto&& [k, v] : *t) {
    const std::string name(k.str());
    const std::string key = "bound." + name;
    lines_[key] = v.source().begin.line;
    if (name == "window") {
      b.window.clear();
      for (const json& x : list(v, key, Kind::kInt, 1, 100, {})) b.window.push_back(x.get<int>());
    } else if (name == "include_final") {
      b.include_final.clear();
      for (const json& x : list(v, key, Kind::kBool, 0, 0, {}))
        b.include_final.push_back(x.get<bool>());
    } else if (name == "distractors") {
      b.distractors.clear();
      for (const json& x : list(v, key, Kind::kString, 0, 0, sps_spec("distractors")->choices))
        b.distractors.push_back(x.get<std::string>());
    } else if (std::find(sps::reading_keys().begin(), sps::reading_keys().end(), name) !=
               sps::reading_keys().end()) {
      b.readings[name] = list(v, key, Kind::kString, 0, 0, sps_spec(name)->choices);
    } else if (name == "combinations") {
      parse_combinations(v, key, b);
    } else if (name == "min_history") {
      b.min_history.clear();
      for (const json& x : list(v, key, Kind::kInt, 0, 1000, {}))
        b.min_history.push_back(x.get<int>());
    } else if (name == "placements") {
      const int n = scalar(v, key, Kind::kInt, 1, 100, false, {}).get<int>();
      b.placement_seeds.clear();
      for (int i = 1; i <= n; ++i) b.placement_seeds.push_back(static_cast<uint64_t>(i));
    } else if (name == "map_sets") {
      b.map_sets = scalar(v, key, Kind::kInt, 1, 1000, false, {}).get<int>();
    } else if (name == "conditions") {
      const toml::array* a = v.as_array();
      if (!a)
        fail(v, key, std::string("expected an array of condition names, got ") + type_name(v));
      for (const toml::node& e : *a) {
        const std::string cond = scalar(e, key, Kind::kString, 0, 0, false, {}).get<std::string>();
        if (const auto why = condition_problem(cond)) fail(e, key, *why);
        b.conditions.push_back(cond);
      }
      if (b.conditions.empty()) fail(v, key, "give at least one condition (or omit the key)");
      if (std::find(b.conditions.begin(), b.conditions.end(), "all") != b.conditions.end()) {
        if (b.conditions.size() > 1)
          fail(v, key, "\"all\" already means every condition; give it alone or list names");
        b.conditions.clear();  // every condition
      }
    } else if (name == "vary") {
      const std::string mode =
          scalar(v, key, Kind::kString, 0, 0, false, {"all-combinations", "one-at-a-time"})
              .get<std::string>();
      b.one_at_a_time = mode == "one-at-a-time";
    } else {
      fail(k.source().begin.line, key, "unknown key (known: " + join(known) + ")");
    }
  }
}

// bound.combinations: an array of inline tables, each a world point of
// settings changed together; every value checked as its own key would be.
void Parser::parse_combinations(const toml::node& v, const std::string& key, Campaign::Bound& b) {
  const toml::array* a = v.as_array();
  if (!a || a->empty())
    fail(v, key, std::string("expected a non-empty array of tables, got ") + type_name(v));
  for (const toml::node& e : *a) {
    const toml::table* t = e.as_table();
    if (!t || t->empty())
      fail(e, key, std::string("each combination is a non-empty table, got ") + type_name(e));
    std::map<std::string, json> point;
    for (auto&& [k, x] : *t) {
      const std::string n(k.str());
      const std::string at = key + "." + n;
      const SettingSpec* spec = nullptr;
      if (n == "window" || n == "include_final" || n == "distractors" || n == "min_history" ||
          std::find(sps::reading_keys().begin(), sps::reading_keys().end(), n) !=
              sps::reading_keys().end()) {
        spec = sps_spec(n);
      } else if (const Setting* s = find_setting(n);
                 s && std::string(s->section) != "training" && s->type != Kind::kIntList) {
        spec = s;
      }
      if (!spec)
        fail(k.source().begin.line, at,
             "a combination holds [planner], [map] or [view] settings, window, include_final, "
             "distractors, min_history or a reading (" +
                 join(sps::reading_keys()) + ")");
      point[n] = scalar(x, at, spec->type, spec->lo, spec->hi, spec->lo_open, spec->choices);
      lines_["bound.combinations." + n] = x.source().begin.line;
    }
    combination_lines_.push_back(e.source().begin.line);
    b.combinations.push_back(std::move(point));
  }
}

// What a campaign without training may not contain.
void Parser::check_world(const toml::table& root, const Campaign& c) {
  if (c.trains()) {
    if (c.bound.one_at_a_time)
      fail(lines_.at("bound.vary"), "bound.vary",
           "\"one-at-a-time\" is for world sweeps (a campaign without training axes)");
    return;
  }
  if (const toml::table* t = section(root, "training"); t && !t->empty())
    fail(t->source().begin.line, "training",
         "a world sweep (no grid.maps, grid.lr, grid.seed, grid.arch) trains nothing; set the "
         "bound's window, include_final, distractors and min_history in [bound]");
  for (const auto& [n, vals] : c.axes)
    if (setting_section(n) == "training")
      fail(axis_value_lines_.at(n).front(), "grid." + n,
           "a world sweep trains nothing: give the bound's settings in [bound] instead");
  if (const toml::table* g = section(root, "grid"))
    if (const toml::node* ta = g->get("test_agents"))
      fail(*ta, "grid.test_agents",
           "a world sweep has one test actor per point: sweep grid.simulations instead");
}

void Parser::parse_analysis(const toml::table& root, Campaign& c) {
  const toml::table* t = section(root, "analysis");
  if (!t) return;
  for (auto&& [k, v] : *t) {
    const std::string name(k.str());
    const std::string key = "analysis." + name;
    if (name == "paired")
      c.paired = scalar(v, key, Kind::kBool, 0, 0, false, {}).get<bool>();
    else if (name == "alpha")
      c.alpha = scalar(v, key, Kind::kFloat, 0, 1, true, {}).get<double>();
    else
      fail(k.source().begin.line, key, "unknown key (known: paired, alpha)");
    if (name == "alpha" && c.alpha >= 1) fail(v, key, "must be < 1, got " + json(c.alpha).dump());
  }
}

Campaign Parser::parse(const std::string& text) {
  check_nesting(text);
  toml::table root;
  try {
    root = toml::parse(text, source_);
  } catch (const toml::parse_error& e) {
    // toml++ may quote a key or value whole: no line of the message is longer
    // than a few echoed values.
    std::string key;
    const uint32_t line = e.source().begin.line;
    std::string what = without_echoed_key(std::string(e.description()), text, line, &key);
    what = echo_text(what, 4 * kMaxEchoedChars);
    fail(line, key, "malformed TOML: " + what);
  }
  Campaign c;
  c.source = source_;
  c.test_agents = {sim::PlannerSettings{}.simulations};
  c.planner = section_defaults("planner");
  c.map = section_defaults("map");
  c.view = section_defaults("view");
  c.training = json::object();

  static const std::vector<std::string> top = {"name",    "description", "root_seed", "grid",
                                               "planner", "map",         "view",      "training",
                                               "bound",   "analysis",    "adaptive"};
  for (auto&& [k, v] : root) {
    const std::string name(k.str());
    if (std::find(top.begin(), top.end(), name) == top.end())
      fail(k.source().begin.line, name, "unknown key (known: " + join(top) + ")");
  }
  const toml::node* name = root.get("name");
  if (!name) fail(1, "name", "required key is missing");
  c.name = scalar(*name, "name", Kind::kString, 0, 0, false, {}).get<std::string>();
  if (c.name.empty()) fail(*name, "name", "must not be empty");
  for (char ch : c.name)
    if (!(std::isalnum(static_cast<unsigned char>(ch)) || ch == '-' || ch == '_' || ch == '.'))
      fail(*name, "name", "use only letters, digits, '-', '_' and '.'");
  // The name becomes a folder (runs/NAME): never the parent or a hidden one.
  if (c.name.front() == '.')
    fail(*name, "name", "must not start with '.' (\"" + c.name.substr(0, 8) + "\")");
  if (c.name.size() > kMaxNameLength)
    fail(*name, "name",
         "must be at most " + std::to_string(kMaxNameLength) + " characters, got " +
             std::to_string(c.name.size()));
  if (const toml::node* d = root.get("description"))
    c.description = scalar(*d, "description", Kind::kString, 0, 0, false, {}).get<std::string>();
  if (const toml::node* s = root.get("root_seed"))
    c.root_seed = scalar(*s, "root_seed", Kind::kInt, 0, kInf, false, {}).get<uint64_t>();

  parse_section(root, "planner", c.planner);
  parse_section(root, "map", c.map);
  parse_section(root, "view", c.view);
  parse_section(root, "training", c.training);
  parse_bound(root, c);
  parse_grid(root, c);
  if (!c.trains()) c.test_agents.clear();  // a world point's test actor: planner.simulations
  for (const auto& [n, vals] : c.axes) {
    const std::string s = setting_section(n);
    json& sec = s == "planner" ? c.planner : s == "map" ? c.map : s == "view" ? c.view : c.training;
    sec.erase(n);  // an axis replaces the section's (default) value
  }
  parse_analysis(root, c);
  c.adaptive = parse_adaptive(root, source_, c);
  check_world(root, c);
  check_job_limit(c);
  check_combinations(c);
  return c;
}

}  // namespace tom::coord::campaign_detail

namespace tom::coord {

Campaign parse_campaign(const std::string& text, const std::string& source, uint64_t max_jobs) {
  return campaign_detail::Parser(source, max_jobs).parse(text);
}

}  // namespace tom::coord
