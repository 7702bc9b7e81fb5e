// The campaign parser's checks across sections: the job limit, every grid
// point's settings, and the nesting of the text before toml++ reads it.
#include "coordinator/campaign/campaign_parser.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <optional>
#include <sstream>

#include "coordinator/campaign/jobs.h"
#include "sim/base/error.h"
#include "sim/dataset.h"
#include "sim/settings.h"
#include "sps/api.h"
#include "sps/placement.h"

namespace tom::coord::campaign_detail {

// Refuses a campaign of more than --max-jobs jobs from its axis sizes alone,
// before any grid point or job is built (the message of check_job_count).
void Parser::check_job_limit(const Campaign& c) const {
  if (max_jobs_ == 0) return;
  check_job_count(c, max_jobs_);  // planner and trainer jobs
  if (!c.bound.present) return;
  // Bound jobs, and a world sweep's test planner jobs: at most one of each per
  // world point and map set.
  const uint64_t per_kind =
      saturating_mul(world_point_count(c), static_cast<uint64_t>(c.bound.map_sets));
  const uint64_t n = saturating_add(job_count_bound(c), saturating_mul(per_kind, 2));
  if (n > max_jobs_)
    throw InputError(c.source + ": campaign '" + c.name + "' expands to up to " +
                     (n == UINT64_MAX ? std::string("more than 2^64") : std::to_string(n)) +
                     " jobs, more than --max-jobs " + std::to_string(max_jobs_) +
                     "; shrink the grid or raise --max-jobs");
}

// Checks that relate several settings, for every combination of axis values
// (each axis changes one setting, so every grid point must be valid). The
// axes of one check group (check_group) are combined, the other axes held at
// their first value: no check reads two groups, so this meets every check of
// every grid point, in at most as many points as the grid has (which
// check_job_limit bounded), usually far fewer.
void Parser::check_combinations(const Campaign& c) {
  std::vector<std::string> names;
  std::vector<int> sizes;
  for (const auto& [n, vals] : c.axes) {
    names.push_back(n);
    sizes.push_back(static_cast<int>(vals.size()));
  }
  // The point of the axis value indices `idx` (-1: the setting's default).
  auto check_at = [&](const std::vector<int>& idx) {
    json sec[4] = {c.planner, c.map, c.view, c.training};
    const char* sec_names[4] = {"planner", "map", "view", "training"};
    std::map<std::string, uint32_t> axis_lines;
    for (size_t i = 0; i < names.size(); ++i) {
      const std::string& n = names[i];
      const std::string s = setting_section(n);
      const json v = idx[i] < 0 ? setting_default(n) : c.axes.at(n)[static_cast<size_t>(idx[i])];
      for (int j = 0; j < 4; ++j)
        if (s == sec_names[j]) sec[j][n] = v;
      if (idx[i] >= 0) axis_lines[n] = axis_value_lines_.at(n)[static_cast<size_t>(idx[i])];
    }
    check_point(c, sec, axis_lines);
  };
  std::vector<int> idx(names.size(), 0);
  if (c.bound.one_at_a_time && !c.trains()) {
    // The defaults, then each value alone (world_points' order).
    std::fill(idx.begin(), idx.end(), -1);
    check_at(idx);
    for (size_t a = 0; a < names.size(); ++a) {
      for (idx[a] = 0; idx[a] < sizes[a]; ++idx[a]) check_at(idx);
      idx[a] = -1;
    }
  } else {
    std::vector<std::string> groups;
    for (const std::string& n : names)
      if (std::find(groups.begin(), groups.end(), check_group(n)) == groups.end())
        groups.push_back(check_group(n));
    if (groups.empty()) check_at(idx);  // no axis: the one point
    for (const std::string& g : groups) {
      std::vector<size_t> members;
      for (size_t i = 0; i < names.size(); ++i)
        if (check_group(names[i]) == g) members.push_back(i);
      std::fill(idx.begin(), idx.end(), 0);
      for (;;) {  // every combination of the group's axes, the first fastest
        check_at(idx);
        size_t k = 0;
        for (; k < members.size(); ++k) {
          if (++idx[members[k]] < sizes[members[k]]) break;
          idx[members[k]] = 0;
        }
        if (k == members.size()) break;
      }
    }
  }
  // bound.combinations: each point from the defaults, its values on top.
  for (size_t i = 0; i < c.bound.combinations.size(); ++i) {
    json sec[4] = {c.planner, c.map, c.view, c.training};
    const char* sec_names[4] = {"planner", "map", "view", "training"};
    std::map<std::string, uint32_t> axis_lines;
    for (const auto& [n, vals] : c.axes)  // world axes at their default; training's as given
      for (int j = 0; j < 3; ++j)
        if (setting_section(n) == sec_names[j]) sec[j][n] = setting_default(n);
    for (const auto& [n, v] : c.bound.combinations[i]) {
      for (int j = 0; j < 3; ++j)
        if (setting_section(n) == sec_names[j]) sec[j][n] = v;
      axis_lines[n] = combination_lines_[i];
    }
    check_point(c, sec, axis_lines);
    const int cap = sec[0].value("step_cap", sim::EpisodeSettings{}.step_cap);
    for (const char* k : {"window", "min_history"}) {
      auto it = c.bound.combinations[i].find(k);
      if (it != c.bound.combinations[i].end() && it->second.get<int>() > cap)
        fail(combination_lines_[i], std::string("bound.combinations.") + k,
             "must be <= planner.step_cap (" + std::to_string(cap) + "), got " + it->second.dump());
    }
  }
}

// The checks of one grid point: `sec` holds its planner, map, view and training
// settings, `axis_lines` the line of each axis value it takes.
void Parser::check_point(const Campaign& c, const json (&sec)[4],
                         const std::map<std::string, uint32_t>& axis_lines) const {
  const json& planner = sec[0];
  const json& map = sec[1];
  const json& training = sec[3];
  // A bound given alone is checked against the other's default too.
  auto default_of = [](const char* name) {
    json d = setting_default(name);  // planner, map, view: the campaign's own defaults
    if (d.is_null())
      for (const SettingSpec& spec : sps::settings_table())
        if (spec.name == std::string(name)) d = spec.fallback;  // training: the trainer's
    return d;
  };
  // A default lower bound gives way to an upper bound given below it
  // (min_epochs is "at most max_epochs"); a lower bound given is checked.
  auto ordered = [&](const json& obj, const char* lo, const char* hi) {
    if (!obj.contains(lo)) return;
    const json& a = obj[lo];
    const bool given_hi = obj.contains(hi);
    const json b = given_hi ? obj[hi] : default_of(hi);
    if (!a.is_number() || !b.is_number() || a.get<double>() <= b.get<double>()) return;
    if (given_hi)
      fail(line_of(hi, axis_lines), setting_section(hi) + "." + hi,
           std::string("must be >= ") + lo + " (" + a.dump() + "), got " + b.dump());
    fail(line_of(lo, axis_lines), setting_section(lo) + "." + lo,
         std::string("must be <= ") + hi + " (" + b.dump() + ", its default), got " + a.dump());
  };
  ordered(map, "min_segments", "max_segments");
  ordered(map, "min_segment_length", "max_segment_length");
  ordered(map, "min_columns", "max_columns");
  ordered(training, "min_epochs", "max_epochs");
  if (training.contains("reg_preset")) {
    for (const char* k : {"l1", "l2", "reduction"}) {
      if (training.contains(k))
        fail(line_of(k, axis_lines), std::string("training.") + k,
             "cannot be combined with training.reg_preset (the preset sets l1, l2 and "
             "reduction)");
    }
  }
  if (training.contains("window")) {
    const int cap = planner.value("step_cap", sim::EpisodeSettings{}.step_cap);
    if (training["window"].get<int>() > cap)
      fail(line_of("window", axis_lines), "training.window",
           "must be <= planner.step_cap (" + std::to_string(cap) + "), got " +
               training["window"].dump());
  }
  if (training.contains("validation_maps")) {
    const int val = training["validation_maps"].get<int>();
    const int smallest = c.maps.front();
    if (val >= smallest)
      fail(line_of("validation_maps", axis_lines), "training.validation_maps",
           "must be < the smallest grid.maps (" + std::to_string(smallest) + ") so that " +
               "training maps remain, got " + std::to_string(val));
  }
  check_sim(c, sec, axis_lines);
}

// The simulator's own checks, as the last word on what it accepts.
void Parser::check_sim(const Campaign& c, const json (&sec)[4],
                       const std::map<std::string, uint32_t>& axis_lines) const {
  const json& planner = sec[0];
  const json& map = sec[1];
  try {
    sim::validate(map_settings(map));
  } catch (const InputError& e) {
    // The line of the setting the simulator's message is about (sim/map.cc).
    const std::string msg = e.what();
    const char* at = "width";
    if (msg.rfind("min free fraction", 0) == 0) at = "min_free_fraction";
    if (msg.rfind("min segments and columns", 0) == 0) {
      // The walls asked for: the columns' line if the campaign gives them.
      const bool columns = axis_lines.count("min_columns") || lines_.count("min_columns");
      at = columns || !(axis_lines.count("min_segments") || lines_.count("min_segments"))
               ? "min_columns"
               : "min_segments";
    }
    fail(line_of(at, axis_lines), "map", msg);
  }
  try {
    sim::validate(view_settings(sec[2]));
  } catch (const InputError& e) {
    fail(line_of("radius", axis_lines), "view", e.what());
  }
  try {
    sim::validate(planner_settings(planner));
    sim::validate(episode_settings(planner));
    for (int s : c.test_agents) {
      json p = planner;
      p["simulations"] = s;
      sim::validate(planner_settings(p));
    }
  } catch (const InputError& e) {
    const bool pad = std::string(e.what()).find("pad_to") != std::string::npos;
    fail(line_of(pad ? "pad_to" : "simulations", axis_lines), pad ? "planner.pad_to" : "planner",
         e.what());
  }
  const int cap = planner.value("step_cap", sim::EpisodeSettings{}.step_cap);
  // A [bound] key's line, or the step cap's when the key takes its default.
  auto bound_line = [&](const char* key) {
    return lines_.count(key) ? lines_.at(key) : line_of("step_cap", axis_lines);
  };
  // The test actors of this point: grid.test_agents, or in a world sweep the
  // point's own planner (jobs.cc).
  const std::vector<int> actors =
      c.trains()
          ? c.test_agents
          : std::vector<int>{planner.value("simulations", sim::PlannerSettings{}.simulations)};
  for (const std::string& cond : c.bound.conditions) {
    if (cond.rfind("agent-", 0) != 0) continue;
    const int sims = static_cast<int>(sps::parse_condition(cond).simulations);
    if (std::find(actors.begin(), actors.end(), sims) == actors.end()) {
      std::string list;
      for (int a : actors) list += (list.empty() ? "" : ", ") + std::to_string(a);
      fail(bound_line("bound.conditions"), "bound.conditions",
           cond + ": the campaign makes no test trajectories with " + std::to_string(sims) +
               " simulations (its test actors: " + list + ")");
    }
  }
  for (int m : c.bound.min_history)
    if (m > cap)
      fail(bound_line("bound.min_history"), "bound.min_history",
           "must be <= planner.step_cap (" + std::to_string(cap) +
               "): no sample has that many past steps, got " + std::to_string(m));
  for (int w : c.bound.window)
    if (w > cap)
      fail(bound_line("bound.window"), "bound.window",
           "must be <= planner.step_cap (" + std::to_string(cap) + "), got " + std::to_string(w));
}

// toml++ turns a dotted key or table header of N parts into N nested tables,
// recursively (a 50,000-part [a.a.a...] header overflowed the stack, issue 28),
// and nests arrays and inline tables up to 256 deep. A campaign needs three
// levels at most, so before toml++ sees the text this scan refuses a key of
// more than kMaxKeyParts parts and arrays or inline tables nested deeper than
// kMaxValueNesting, naming the line. It follows only what it must: comments,
// the four kinds of strings (a dot or bracket in a string or quoted key is not
// one), and whether a key or a value is being read; anything malformed is left
// to toml++.
void Parser::check_nesting(const std::string& t) const {
  const size_t n = t.size();
  uint32_t line = 1;
  std::vector<char> open;  // the '[' and '{' enclosing the value being read
  bool key = true;         // reading a key (or a table header), not a value
  size_t parts = 1;        // parts of the key being read
  size_t i = 0;
  // Skips the string starting at t[i] (a quote), counting the lines it spans.
  auto skip_string = [&] {
    const char q = t[i];
    const bool multi = i + 2 < n && t[i + 1] == q && t[i + 2] == q;
    i += multi ? 3 : 1;
    while (i < n) {
      const char ch = t[i];
      if (ch == '\\' && q == '"') {
        if (i + 1 < n && t[i + 1] == '\n') ++line;
        i += 2;
        continue;
      }
      if (ch == '\n') {
        if (!multi) return;  // unterminated: toml++ says so
        ++line;
      }
      if (ch == q && (!multi || (i + 2 < n && t[i + 1] == q && t[i + 2] == q))) {
        i += multi ? 3 : 1;
        while (multi && i < n && t[i] == q) ++i;  // up to two quotes end the content
        return;
      }
      ++i;
    }
  };
  auto key_starts = [&] {
    key = true;
    parts = 1;
  };
  while (i < n) {
    const char ch = t[i];
    if (ch == '"' || ch == '\'') {
      skip_string();
      continue;
    }
    ++i;
    if (ch == '\n') {
      ++line;
      if (open.empty()) key_starts();  // a value ends with its line, unless in an array
    } else if (ch == '#') {
      while (i < n && t[i] != '\n') ++i;
    } else if (key) {
      if (ch == '.' && ++parts > kMaxKeyParts)
        fail(line, "",
             "a key or table header of more than " + std::to_string(kMaxKeyParts) +
                 " dotted parts (a campaign nests 3 levels at most)");
      if (ch == '=' || ch == ']') key = false;  // a value, or the rest of a header line
      if (ch == '}' && !open.empty()) {         // an empty inline table
        open.pop_back();
        key = false;
      }
    } else if (ch == '[' || ch == '{') {
      open.push_back(ch);
      if (open.size() > kMaxValueNesting)
        fail(line, "",
             "arrays or inline tables nested more than " + std::to_string(kMaxValueNesting) +
                 " deep (a campaign nests 3 levels at most)");
      if (ch == '{') key_starts();
    } else if ((ch == ']' || ch == '}') && !open.empty()) {
      open.pop_back();
    } else if (ch == ',' && !open.empty() && open.back() == '{') {
      key_starts();
    }
  }
}

}  // namespace tom::coord::campaign_detail
