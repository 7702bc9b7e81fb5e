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

#include "coordinator/campaign/adaptive_spec.h"
#include "coordinator/campaign/campaign_internal.h"
#include "coordinator/campaign/jobs.h"
#include "sim/base/error.h"
#include "sim/dataset.h"
#include "sim/settings.h"
#include "sps/api.h"
#include "sps/placement.h"

namespace tom::coord {

std::string echo_text(const std::string& text, size_t limit) {
  if (text.size() <= limit) return text;
  size_t cut = limit > 3 ? limit - 3 : limit;
  while (cut > 0 && (static_cast<unsigned char>(text[cut]) & 0xC0) == 0x80) --cut;  // UTF-8
  return text.substr(0, cut) + "... (" + std::to_string(text.size()) + " characters)";
}

namespace {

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

}  // namespace

namespace campaign_detail {

std::string join(const std::vector<std::string>& v, const char* sep) {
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

}  // namespace campaign_detail

using namespace campaign_detail;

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

std::optional<std::string> path_lookup_problem(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 || errno == ENOENT) return std::nullopt;
  std::string why = std::strerror(errno);
  if (!why.empty()) why[0] = static_cast<char>(std::tolower(static_cast<unsigned char>(why[0])));
  return why;
}

Campaign load_campaign(const std::string& path, uint64_t max_jobs) {
  // A symlink loop is not "no such file" (which exists() would say).
  if (const auto why = path_lookup_problem(path))
    throw InputError(path + ": cannot read campaign file: " + *why);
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

}  // namespace tom::coord
