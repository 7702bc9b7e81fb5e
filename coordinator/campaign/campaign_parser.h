// The campaign file parser (class Parser), shared by campaign_parser.cc (the
// sections) and campaign_checks.cc (the checks across them). Not a public
// header: it includes toml++.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <toml++/toml.h>

#include "coordinator/campaign/campaign_internal.h"
#include "sim/base/error.h"

namespace tom::coord::campaign_detail {

// Parses campaign text, remembering where each value came from.
class Parser {
 public:
  Parser(std::string source, uint64_t max_jobs) : source_(std::move(source)), max_jobs_(max_jobs) {}

  Campaign parse(const std::string& text);

 private:
  [[noreturn]] void fail(uint32_t line, const std::string& key, const std::string& what) const {
    std::string msg = source_ + ":" + std::to_string(line == 0 ? 1 : line) + ": ";
    if (!key.empty()) msg += "key '" + echo_text(key) + "': ";
    msg += what;
    std::replace(msg.begin(), msg.end(), '\n', ' ');
    throw InputError(msg);
  }
  [[noreturn]] void fail(const toml::node& n, const std::string& key,
                         const std::string& what) const {
    fail(n.source().begin.line, key, what);
  }

  static const char* type_name(const toml::node& n) {
    switch (n.type()) {
      case toml::node_type::table:
        return "a table";
      case toml::node_type::array:
        return "an array";
      case toml::node_type::string:
        return "a string";
      case toml::node_type::integer:
        return "an integer";
      case toml::node_type::floating_point:
        return "a float";
      case toml::node_type::boolean:
        return "a boolean";
      case toml::node_type::date:
        return "a date";
      case toml::node_type::time:
        return "a time";
      case toml::node_type::date_time:
        return "a date-time";
      default:
        return "nothing";
    }
  }

  // Converts one scalar TOML value to JSON under the rules of `kind` and bounds.
  json scalar(const toml::node& n, const std::string& key, Kind kind, double lo, double hi,
              bool lo_open, const std::vector<std::string>& choices) const {
    switch (kind) {
      case Kind::kInt: {
        if (!n.is_integer()) fail(n, key, std::string("expected an integer, got ") + type_name(n));
        const int64_t v = n.as_integer()->get();
        check_range(n, key, static_cast<double>(v), lo, hi, lo_open, json(v).dump());
        return json(v);
      }
      case Kind::kFloat: {
        double v = 0;
        if (n.is_integer())
          v = static_cast<double>(n.as_integer()->get());
        else if (n.is_floating_point())
          v = n.as_floating_point()->get();
        else
          fail(n, key, std::string("expected a number, got ") + type_name(n));
        if (!std::isfinite(v)) fail(n, key, "must be a finite number");
        check_range(n, key, v, lo, hi, lo_open, json(v).dump());
        return json(v);
      }
      case Kind::kBool:
        if (!n.is_boolean())
          fail(n, key, std::string("expected true or false, got ") + type_name(n));
        return json(n.as_boolean()->get());
      case Kind::kString: {
        if (!n.is_string()) fail(n, key, std::string("expected a string, got ") + type_name(n));
        const std::string v = n.as_string()->get();
        if (!choices.empty() && std::find(choices.begin(), choices.end(), v) == choices.end())
          fail(n, key, "unknown value \"" + echo_text(v) + "\" (valid: " + join(choices) + ")");
        return json(v);
      }
      case Kind::kIntList: {
        const toml::array* a = n.as_array();
        if (!a) fail(n, key, std::string("expected an array of integers, got ") + type_name(n));
        json out = json::array();
        for (const toml::node& e : *a) {
          json v = scalar(e, key, Kind::kInt, lo, hi, lo_open, {});
          if (!out.empty() && v.get<int64_t>() <= out.back().get<int64_t>())
            fail(e, key, "values must be strictly increasing");
          out.push_back(v);
        }
        return out;
      }
    }
    return json();
  }

  void check_range(const toml::node& n, const std::string& key, double v, double lo, double hi,
                   bool lo_open, const std::string& shown) const {
    auto bound = [](double b) {  // whole bounds print as integers: "> 0", not "> 0.0"
      return b == std::floor(b) && std::abs(b) < 1e15 ? std::to_string(static_cast<int64_t>(b))
                                                      : json(b).dump();
    };
    if (lo_open ? !(v > lo) : !(v >= lo))
      fail(n, key,
           std::string("must be ") + (lo_open ? "> " : ">= ") + bound(lo) + ", got " + shown);
    if (v > hi) fail(n, key, "must be <= " + bound(hi) + ", got " + shown);
  }

  json setting_value(const Setting& s, const toml::node& n, const std::string& key) const {
    json v = scalar(n, key, s.type, s.lo, s.hi, s.lo_open, s.choices);
    check_trainer_float(s, v, n.source().begin.line, key);
    return v;
  }

  void check_trainer_float(const Setting& s, const json& v, uint32_t line,
                           const std::string& key) const {
    if (!v.is_number()) return;
    if (const auto why = trainer_float_problem(s, v.get<double>())) fail(line, key, *why);
  }

  // A grid axis: a non-empty array of distinct scalars. Returns the values
  // sorted, each with the line it was written on.
  std::vector<std::pair<json, uint32_t>> axis(const toml::node& n, const std::string& key,
                                              Kind kind, double lo, double hi, bool lo_open,
                                              const std::vector<std::string>& choices) const {
    const toml::array* a = n.as_array();
    if (!a) fail(n, key, std::string("a grid axis must be an array, got ") + type_name(n));
    if (a->empty()) fail(n, key, "empty grid axis (give at least one value)");
    std::vector<std::pair<json, uint32_t>> values;
    values.reserve(a->size());
    for (const toml::node& e : *a)
      values.emplace_back(scalar(e, key, kind, lo, hi, lo_open, choices), e.source().begin.line);
    // Sorted (stable: equal values in file order), duplicates are neighbours:
    // O(n log n), so a 1 MiB axis is checked within a second. The value named
    // is the first in the file that repeats an earlier one.
    std::vector<size_t> order(values.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(),
                     [&](size_t x, size_t y) { return values[x].first < values[y].first; });
    size_t repeat = values.size(), first = 0, run = 0;  // run: the value's first occurrence
    for (size_t k = 1; k < order.size(); ++k) {
      if (!(values[order[k]].first == values[order[k - 1]].first)) {
        run = k;
      } else if (order[k] < repeat) {
        repeat = order[k];
        first = order[run];
      }
    }
    if (repeat < values.size())
      fail(values[repeat].second, key,
           "duplicate value " + echo_text(values[repeat].first.dump()) + " (also on line " +
               std::to_string(values[first].second) + ")");
    std::vector<std::pair<json, uint32_t>> out;
    out.reserve(values.size());
    for (size_t i : order) out.push_back(std::move(values[i]));
    return out;
  }

  const toml::table* section(const toml::table& root, const char* name) const {
    const toml::node* n = root.get(name);
    if (!n) return nullptr;
    if (!n->is_table())
      fail(*n, name, std::string("expected a table [") + name + "], got " + type_name(*n));
    return n->as_table();
  }

  void check_nesting(const std::string& text) const;
  void parse_section(const toml::table& root, const char* name, json& out);
  void parse_grid(const toml::table& root, Campaign& c);
  void parse_bound(const toml::table& root, Campaign& c);
  void parse_combinations(const toml::node& v, const std::string& key, Campaign::Bound& b);
  void check_world(const toml::table& root, const Campaign& c);
  void parse_analysis(const toml::table& root, Campaign& c);
  void check_job_limit(const Campaign& c) const;
  void check_combinations(const Campaign& c);
  void check_point(const Campaign& c, const json (&sec)[4],
                   const std::map<std::string, uint32_t>& axis_lines) const;
  void check_sim(const Campaign& c, const json (&sec)[4],
                 const std::map<std::string, uint32_t>& axis_lines) const;

  uint32_t line_of(const std::string& setting,
                   const std::map<std::string, uint32_t>& axis_lines) const {
    auto it = axis_lines.find(setting);
    if (it != axis_lines.end()) return it->second;
    auto b = lines_.find(setting);
    if (b != lines_.end()) return b->second;
    auto s = section_lines_.find(setting_section(setting));
    return s != section_lines_.end() ? s->second : 1;
  }

  std::string source_;
  uint64_t max_jobs_ = kDefaultMaxJobs;                            // 0 = no limit
  std::map<std::string, uint32_t> lines_;                          // setting -> line in its section
  std::map<std::string, uint32_t> section_lines_;                  // section -> header line
  std::map<std::string, std::vector<uint32_t>> axis_value_lines_;  // axis -> line per sorted value
  uint32_t grid_line_ = 1;
  std::vector<uint32_t> combination_lines_;  // bound.combinations: line of each
};

}  // namespace tom::coord::campaign_detail
