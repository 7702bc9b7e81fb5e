#include "coordinator/campaign/campaign.h"

#include <sys/stat.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <optional>
#include <sstream>

#include <toml++/toml.h>

#include "coordinator/campaign/adaptive_spec.h"
#include "coordinator/campaign/jobs.h"
#include "sim/base/error.h"
#include "sim/dataset.h"
#include "sim/settings.h"
#include "sps/api.h"
#include "sps/encoding.h"

namespace tom::coord {

std::string echo_text(const std::string& text, size_t limit) {
  if (text.size() <= limit) return text;
  size_t cut = limit > 3 ? limit - 3 : limit;
  while (cut > 0 && (static_cast<unsigned char>(text[cut]) & 0xC0) == 0x80) --cut;  // UTF-8
  return text.substr(0, cut) + "... (" + std::to_string(text.size()) + " characters)";
}

namespace {

using nlohmann::json;

constexpr double kInf = std::numeric_limits<double>::infinity();

// Setting types as the campaign parser names them.
using Kind = SettingType;
using Setting = SettingSpec;

// Every setting a campaign may give: the simulator's table ([planner], [map],
// [view]) and the trainer's ([training]), as sim/ and sps/ define them.
const std::vector<Setting>& registry() {
  static const std::vector<Setting> r = [] {
    std::vector<Setting> out;
    for (const auto* table : {&sim::settings_table(), &sps::settings_table()})
      for (const Setting& s : *table)
        if (s.in_campaign) out.push_back(s);
    return out;
  }();
  return r;
}

const Setting* find_setting(const std::string& name) {
  return tom::find_setting(registry(), name);
}

const Setting* find_setting(const std::string& section, const std::string& name) {
  const Setting* s = find_setting(name);
  return (s && section == s->section) ? s : nullptr;
}

// The message for a former spelling of a setting ("" if `name` is none).
std::string renamed(const std::string& name) {
  const Setting* s = renamed_setting(registry(), name);
  if (!s) return "";
  return std::string("renamed: write ") + s->section + "." + s->name + " (the trainer's name)";
}

std::string join(const std::vector<std::string>& v, const char* sep = ", ") {
  std::string out;
  for (size_t i = 0; i < v.size(); ++i) out += (i ? sep : "") + v[i];
  return out;
}

// `message` with every `text` in it echoed as echo_text(text): for messages
// made by others (toml++, sps) that quote a value whole.
std::string echoed_in(std::string message, const std::string& text) {
  if (text.size() <= kMaxEchoedChars) return message;
  const std::string shown = echo_text(text);
  for (size_t at = message.find(text); at != std::string::npos;
       at = message.find(text, at + shown.size()))
    message.replace(at, text.size(), shown);
  return message;
}

// Line `line` (1-based) of `text`, "" past its end.
std::string line_of(const std::string& text, uint32_t line) {
  size_t at = 0;
  for (uint32_t l = 1; l < line && at != std::string::npos; ++l) {
    at = text.find('\n', at);
    if (at != std::string::npos) ++at;
  }
  if (at == std::string::npos || at >= text.size()) return "";
  const size_t end = text.find('\n', at);
  return text.substr(at, end == std::string::npos ? std::string::npos : end - at);
}

// The dotted key `s` starts with at `*at` as its writer meant it: bare and
// quoted parts, each unquoted and trimmed, joined by '.'; *at moves past it.
// "" if no key starts there.
std::string dotted_key(const std::string& s, size_t* at) {
  std::string key;
  size_t i = *at;
  auto blanks = [&] {
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t')) ++i;
  };
  for (;;) {
    blanks();
    std::string part;
    if (i < s.size() && (s[i] == '"' || s[i] == '\'')) {
      const char q = s[i++];
      while (i < s.size() && s[i] != q) {
        if (q == '"' && s[i] == '\\' && i + 1 < s.size()) ++i;  // an escaped character
        part += s[i++];
      }
      if (i < s.size()) ++i;
    } else {
      while (i < s.size() &&
             (std::isalnum(static_cast<unsigned char>(s[i])) || s[i] == '_' || s[i] == '-'))
        part += s[i++];
    }
    const size_t b = part.find_first_not_of(" \t"), e = part.find_last_not_of(" \t");
    part = b == std::string::npos ? "" : part.substr(b, e - b + 1);
    if (part.empty()) break;
    key += (key.empty() ? "" : ".") + part;
    blanks();
    if (i >= s.size() || s[i] != '.') break;
    ++i;
  }
  *at = i;
  return key;
}

// The key line `line` of `text` defines, as its writer wrote it (see
// dotted_key), under the table header above it: "grid.maps" for a `"maps"`
// under [grid]; a table header's own key for "[a.b]" or "[[a.b]]". "" if the
// line starts with no key.
std::string key_written_at(const std::string& text, uint32_t line) {
  auto header = [](const std::string& l, std::string* key) {
    size_t at = l.find_first_not_of(" \t");
    if (at == std::string::npos || l[at] != '[') return false;
    at = l.find_first_not_of('[', at);
    if (at == std::string::npos) return false;
    *key = dotted_key(l, &at);
    return true;
  };
  const std::string l = line_of(text, line);
  std::string key;
  if (header(l, &key)) return key;
  size_t at = 0;
  key = dotted_key(l, &at);
  if (key.empty()) return "";
  for (uint32_t up = line; up > 1; --up) {
    std::string table;
    if (header(line_of(text, up - 1), &table)) return table.empty() ? key : table + "." + key;
  }
  return key;
}

// toml++'s message for a redefined key quotes the key from a buffer of its
// own, which can be garbled ('"mamaps" ' for a second `"maps"`): `what`
// without that quote, and the key as written on `line` in *key; `what`
// unchanged for other messages.
std::string without_echoed_key(const std::string& what, const std::string& text, uint32_t line,
                               std::string* key) {
  for (const char* form : {"cannot redefine existing", "cannot insert '"}) {
    const size_t at = what.find(form);
    if (at == std::string::npos) continue;
    const size_t open = what.find('\'', at);
    if (open == std::string::npos) return what;
    size_t close = what.find("' as ", open + 1);
    if (close == std::string::npos) close = what.find("' into ", open + 1);
    if (close == std::string::npos) close = what.rfind('\'');
    if (close == open) return what;
    *key = key_written_at(text, line);
    if (key->empty()) return what;
    const size_t from = open > 0 && what[open - 1] == ' ' ? open - 1 : open;
    return what.substr(0, from) + what.substr(close + 1);
  }
  return what;
}

// nullopt if `c` names a condition the trainer and the bound both read (their
// own parser decides, so a campaign cannot accept what its jobs then refuse);
// otherwise why not.
std::optional<std::string> condition_problem(const std::string& c) {
  if (c == "all") return std::nullopt;
  try {
    sps::parse_condition(c);
    return std::nullopt;
  } catch (const InputError& e) {
    return echoed_in(e.what(), c);
  }
}

// The trainer's entry for a [bound] key (window, distractors, a reading...).
const SettingSpec* sps_spec(const std::string& name) {
  for (const SettingSpec& s : sps::settings_table())
    if (name == s.name) return &s;
  return nullptr;
}

// Defaults of the sim-side sections, from the simulator's table.
json section_defaults(const std::string& section) {
  json out = json::object();
  if (section == "training") return out;  // the trainer's defaults apply unless set
  for (const Setting& s : registry())
    if (section == s.section && !s.omit_default) out[s.name] = s.fallback;
  return out;
}

uint64_t saturating_mul(uint64_t a, uint64_t b) {
  return a != 0 && b > UINT64_MAX / a ? UINT64_MAX : a * b;
}

uint64_t saturating_add(uint64_t a, uint64_t b) {
  return a > UINT64_MAX - b ? UINT64_MAX : a + b;
}

// How many points world_points(c) has, from the axis sizes alone (it mirrors
// world_points: the planner, map and view axes and the [bound] lists of more
// than one value), saturating at UINT64_MAX. O(number of axes).
uint64_t world_point_count(const Campaign& c) {
  std::vector<uint64_t> sizes;
  for (const auto& [n, vals] : c.axes) {
    const std::string s = setting_section(n);
    if (s == "planner" || s == "map" || s == "view") sizes.push_back(vals.size());
  }
  const Campaign::Bound& b = c.bound;
  for (size_t k :
       {b.window.size(), b.include_final.size(), b.distractors.size(), b.min_history.size()})
    if (k > 1) sizes.push_back(k);
  for (const auto& [name, vals] : b.readings)
    if (vals.size() > 1) sizes.push_back(vals.size());
  uint64_t n = 1;
  if (b.one_at_a_time && !c.trains()) {
    for (uint64_t k : sizes) n = saturating_add(n, k);
    return saturating_add(n, b.combinations.size());
  }
  for (uint64_t k : sizes) n = saturating_mul(n, k);
  return saturating_add(n, b.combinations.size());
}

// The group of a setting for the checks that relate several settings
// (Parser::check_point, Parser::check_sim). Every such check reads the
// settings of one group only: the map generator's, the view's, the planner's
// and the episode's (with training.window, which must be <= planner.step_cap),
// the trainer's. So the combinations of each group's axes alone, the other
// axes at one value, meet every check of every grid point, and a grid of 5
// map axes and 5 training axes costs 2 x 64^5 points to check, not 64^10.
// A new check that relates two groups must join them here.
std::string check_group(const std::string& setting) {
  if (setting == "window") return "planner";
  return setting_section(setting);
}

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
    const std::string why = trainer_float_problem(s, v.get<double>());
    if (!why.empty()) fail(line, key, why);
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

void Parser::parse_section(const toml::table& root, const char* name, json& out) {
  const toml::table* t = section(root, name);
  if (!t) return;
  section_lines_[name] = t->source().begin.line;
  for (auto&& [k, v] : *t) {
    const std::string key = std::string(name) + "." + std::string(k.str());
    const Setting* s = find_setting(name, std::string(k.str()));
    if (const std::string now = renamed(std::string(k.str())); !s && !now.empty())
      fail(k.source().begin.line, key, now);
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
      if (const std::string now = renamed(name); !s && !now.empty())
        fail(k.source().begin.line, key, now);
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

void diff_into(const json& a, const json& b, const std::string& path,
               std::vector<std::string>& out) {
  if (a.is_object() && b.is_object()) {
    std::vector<std::string> keys;
    for (auto it = a.begin(); it != a.end(); ++it) keys.push_back(it.key());
    for (auto it = b.begin(); it != b.end(); ++it)
      if (!a.contains(it.key())) keys.push_back(it.key());
    std::sort(keys.begin(), keys.end());
    for (const std::string& k : keys) {
      const std::string p = path.empty() ? k : path + "." + k;
      if (!a.contains(k))
        out.push_back(p + ": (absent) -> " + b[k].dump());
      else if (!b.contains(k))
        out.push_back(p + ": " + a[k].dump() + " -> (absent)");
      else
        diff_into(a[k], b[k], p, out);
    }
    return;
  }
  if (a.dump() != b.dump())
    out.push_back((path.empty() ? "(spec)" : path) + ": " + a.dump() + " -> " + b.dump());
}

}  // namespace

std::string setting_section(const std::string& name) {
  const Setting* s = find_setting(name);
  return s ? s->section : "";
}

std::string trainer_float_problem(const SettingSpec& s, double v) {
  constexpr double kMax = std::numeric_limits<float>::max();
  if (s.type != SettingType::kFloat || s.section != std::string("training") || !std::isfinite(v) ||
      std::abs(v) <= kMax)
    return "";
  return "must be at most " + json(kMax).dump() +
         " in magnitude (the largest float: the trainer computes in single precision), got " +
         json(v).dump();
}

json setting_default(const std::string& name) {
  const std::string s = setting_section(name);
  if (s != "planner" && s != "map" && s != "view") return json();
  const json d = section_defaults(s);
  return d.contains(name) ? d.at(name) : json();
}

std::vector<std::map<std::string, json>> world_points(const Campaign& c) {
  // The world axes: planner/map/view grid axes, then the [bound] lists of more than
  // one value.
  struct Axis {
    std::string name;
    std::vector<json> values;
  };
  std::vector<Axis> axes;
  for (const auto& [n, vals] : c.axes) {
    const std::string s = setting_section(n);
    if (s == "planner" || s == "map" || s == "view") axes.push_back({n, vals});
  }
  const Campaign::Bound& b = c.bound;
  auto add = [&](const char* name, const std::vector<json>& vals) {
    if (vals.size() > 1) axes.push_back({name, vals});
  };
  add("window", std::vector<json>(b.window.begin(), b.window.end()));
  add("include_final", std::vector<json>(b.include_final.begin(), b.include_final.end()));
  add("distractors", std::vector<json>(b.distractors.begin(), b.distractors.end()));
  add("min_history", std::vector<json>(b.min_history.begin(), b.min_history.end()));
  for (const auto& [n, vals] : b.readings) add(n.c_str(), vals);
  std::vector<std::map<std::string, json>> out;
  if (b.one_at_a_time && !c.trains()) {
    out.emplace_back();
    for (const Axis& a : axes)
      for (const json& v : a.values) out.push_back({{a.name, v}});
    for (const auto& p : b.combinations) out.push_back(p);
    return out;
  }
  std::vector<size_t> idx(axes.size(), 0);
  for (;;) {
    std::map<std::string, json> p;
    for (size_t i = 0; i < axes.size(); ++i) p[axes[i].name] = axes[i].values[idx[i]];
    out.push_back(std::move(p));
    size_t i = 0;
    for (; i < axes.size(); ++i) {
      if (++idx[i] < axes[i].values.size()) break;
      idx[i] = 0;
    }
    if (i == axes.size()) break;
  }
  for (const auto& p : b.combinations) out.push_back(p);
  return out;
}

std::vector<std::string> setting_names(const std::string& section) {
  std::vector<std::string> out;
  for (const Setting& s : registry())
    if (section == s.section) out.emplace_back(s.name);
  return out;
}

json Campaign::canonical() const {
  json grid = {
      {"maps", maps}, {"lr", lr}, {"seed", seeds}, {"arch", archs}, {"test_agents", test_agents}};
  for (const auto& [n, vals] : axes) grid[n] = vals;
  json spec = {{"format", kCampaignFormat},
               {"name", name},
               {"description", description},
               {"root_seed", root_seed},
               {"grid", grid},
               {"planner", planner},
               {"map", map},
               {"view", view},
               {"training", training},
               {"analysis", {{"paired", paired}, {"alpha", alpha}}}};
  // Only campaigns with a [bound] table carry the key, so that the specs (and hashes)
  // of the other campaigns, and the ledgers that hold them, stay as they were.
  if (bound.present)
    spec["bound"] = {{"window", bound.window},
                     {"include_final", bound.include_final},
                     {"distractors", bound.distractors},
                     {"min_history", bound.min_history},
                     {"placement_seeds", bound.placement_seeds},
                     {"map_sets", bound.map_sets},
                     {"conditions", bound.conditions},
                     {"vary", bound.one_at_a_time ? "one-at-a-time" : "all-combinations"}};
  // Likewise readings and combinations: only where given.
  if (bound.present && !bound.readings.empty()) spec["bound"]["readings"] = bound.readings;
  if (bound.present && !bound.combinations.empty())
    spec["bound"]["combinations"] = bound.combinations;
  // Likewise [adaptive].
  if (adaptive.present) spec["adaptive"] = adaptive_to_json(adaptive);
  return spec;
}

std::string Campaign::hash() const {
  return json_hash(canonical());
}

std::string path_lookup_problem(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 || errno == ENOENT) return "";
  std::string why = std::strerror(errno);
  if (!why.empty()) why[0] = static_cast<char>(std::tolower(static_cast<unsigned char>(why[0])));
  return why;
}

Campaign load_campaign(const std::string& path, uint64_t max_jobs) {
  // A symlink loop is not "no such file" (which exists() would say).
  if (const std::string why = path_lookup_problem(path); !why.empty())
    throw InputError(path + ": cannot read campaign file: " + why);
  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
    throw InputError(path + ": cannot read campaign file: no such file");
  if (!std::filesystem::is_regular_file(path, ec))
    throw InputError(path + ": cannot read campaign file: not a regular file");
  const auto size = std::filesystem::file_size(path, ec);
  if (!ec && size > kMaxCampaignFileBytes)
    throw InputError(path + ": campaign file is " + std::to_string(size) +
                     " bytes, more than the " + std::to_string(kMaxCampaignFileBytes) +
                     " a campaign file may have");
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  if (!in.good() && !in.eof()) throw InputError(path + ": cannot read campaign file");
  return parse_campaign(text.str(), path, max_jobs);
}

Campaign parse_campaign(const std::string& text, const std::string& source, uint64_t max_jobs) {
  return Parser(source, max_jobs).parse(text);
}

Campaign campaign_from_spec(const json& spec) {
  try {
    if (!spec.is_object() || spec.value("format", 0) != kCampaignFormat)
      throw InputError("not a campaign spec of format " + std::to_string(kCampaignFormat));
    Campaign c;
    c.source = "(ledger spec)";
    c.name = spec.at("name").get<std::string>();
    c.description = spec.at("description").get<std::string>();
    c.root_seed = spec.at("root_seed").get<uint64_t>();
    const json& g = spec.at("grid");
    c.maps = g.at("maps").get<std::vector<int>>();
    c.lr = g.at("lr").get<std::vector<double>>();
    c.seeds = g.at("seed").get<std::vector<uint64_t>>();
    c.archs = g.at("arch").get<std::vector<std::string>>();
    c.test_agents = g.at("test_agents").get<std::vector<int>>();
    for (auto it = g.begin(); it != g.end(); ++it) {
      const std::string& k = it.key();
      if (k == "maps" || k == "lr" || k == "seed" || k == "arch" || k == "test_agents") continue;
      if (setting_section(k).empty()) throw InputError("unknown grid axis '" + k + "'");
      c.axes[k] = it.value().get<std::vector<json>>();
    }
    c.planner = spec.at("planner");
    c.map = spec.at("map");
    c.view = spec.at("view");
    c.training = spec.at("training");
    c.paired = spec.at("analysis").at("paired").get<bool>();
    c.alpha = spec.at("analysis").at("alpha").get<double>();
    if (spec.contains("adaptive")) c.adaptive = adaptive_from_json(spec.at("adaptive"));
    if (spec.contains("bound")) {
      const json& b = spec.at("bound");
      c.bound.present = true;
      c.bound.window = b.at("window").get<std::vector<int>>();
      c.bound.include_final = b.at("include_final").get<std::vector<bool>>();
      c.bound.distractors = b.at("distractors").get<std::vector<std::string>>();
      c.bound.min_history = b.at("min_history").get<std::vector<int>>();
      c.bound.placement_seeds = b.at("placement_seeds").get<std::vector<uint64_t>>();
      c.bound.map_sets = b.at("map_sets").get<int>();
      c.bound.conditions = b.at("conditions").get<std::vector<std::string>>();
      c.bound.one_at_a_time = b.at("vary").get<std::string>() == "one-at-a-time";
      if (b.contains("readings"))
        c.bound.readings = b.at("readings").get<std::map<std::string, std::vector<json>>>();
      if (b.contains("combinations"))
        c.bound.combinations = b.at("combinations").get<std::vector<std::map<std::string, json>>>();
    }
    return c;
  } catch (const json::exception& e) {
    throw InputError(std::string("malformed campaign spec: ") + e.what());
  }
}

namespace {
// The sim settings of one JSON section (keys of sim::settings_table(); others
// are skipped), on top of the sim defaults.
sim::DatasetSettings section_settings(const json& j) {
  sim::DatasetSettings d;
  if (j.is_object())
    for (auto it = j.begin(); it != j.end(); ++it)
      sim::set_setting(d, it.key(), it.value(), "setting");
  return d;
}
}  // namespace

sim::MapSettings map_settings(const json& m) {
  return section_settings(m).map;
}

sim::ViewSettings view_settings(const json& v) {
  return section_settings(v).view;
}

sim::PlannerSettings planner_settings(const json& p) {
  return section_settings(p).planner;
}

sim::EpisodeSettings episode_settings(const json& p) {
  return section_settings(p).episode;
}

std::string settings_markdown(const std::string& section) {
  std::string out = "| key | type | default | meaning |\n|---|---|---|---|\n";
  for (const Setting& s : registry()) {
    if (section != s.section) continue;
    std::string help = s.help;
    for (const auto& old : s.old_names) help += " (formerly `" + old + "`, now refused)";
    out += std::string("| `") + s.name + "` | " + setting_domain_text(s, true) + " | " +
           (s.fallback.is_null() ? std::string("none") : "`" + s.fallback.dump() + "`") + " | " +
           help + " |\n";
  }
  return out;
}

std::string canonical_dump(const json& j) {
  return j.dump();
}

std::string fnv1a64_hex(const void* data, size_t size) {
  return sim::hex64(sim::fnv1a64(static_cast<const uint8_t*>(data), size));
}

std::string json_hash(const json& j) {
  const std::string s = canonical_dump(j);
  return fnv1a64_hex(s.data(), s.size());
}

std::vector<std::string> diff_specs(const json& before, const json& after) {
  std::vector<std::string> out;
  diff_into(before, after, "", out);
  return out;
}

}  // namespace tom::coord
