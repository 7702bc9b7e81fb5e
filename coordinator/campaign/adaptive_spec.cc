#include "coordinator/campaign/adaptive_spec.h"

#include <algorithm>
#include <cmath>

#include "sim/base/error.h"

namespace tom::coord {
namespace {

using nlohmann::json;

[[noreturn]] void fail(const std::string& source, const toml::node& n, const std::string& key,
                       const std::string& what) {
  const uint32_t line = n.source().begin.line;
  throw InputError(source + ":" + std::to_string(line == 0 ? 1 : line) + ": key '" +
                   echo_text(key) + "': " + what);
}

std::string join(const std::vector<std::string>& v) {
  std::string out;
  for (const auto& s : v) out += (out.empty() ? "" : ", ") + s;
  return out;
}

std::string text_of(const std::string& source, const toml::node& n, const std::string& key,
                    const std::vector<std::string>& choices) {
  const auto s = n.value<std::string>();
  if (!s) fail(source, n, key, "expected a string (one of " + join(choices) + ")");
  if (std::find(choices.begin(), choices.end(), *s) == choices.end())
    fail(source, n, key, "'" + echo_text(*s) + "' is not one of " + join(choices));
  return *s;
}

int64_t int_of(const std::string& source, const toml::node& n, const std::string& key) {
  const auto v = n.value_exact<int64_t>();
  if (!v) fail(source, n, key, "expected an integer");
  return *v;
}

// adaptive.looks: ascending seed counts in [2, max_seeds].
std::vector<int> parse_looks(const std::string& source, const toml::node& v, const std::string& key,
                             int max_seeds) {
  std::vector<int> looks;
  const toml::array* arr = v.as_array();
  if (!arr || arr->empty()) fail(source, v, key, "expected a non-empty array of seed counts");
  for (const toml::node& x : *arr) {
    const int64_t n = int_of(source, x, key);
    if (n < 2)
      fail(source, x, key, "a look needs at least 2 seeds per arm, got " + std::to_string(n));
    if (n > max_seeds)
      fail(source, x, key,
           "look " + std::to_string(n) + " is above the maximum, the " + std::to_string(max_seeds) +
               " seeds of grid.seed");
    if (!looks.empty() && n <= looks.back())
      fail(source, x, key, "looks must be strictly ascending");
    looks.push_back(static_cast<int>(n));
  }
  return looks;
}

void check_rules(const std::string& source, const toml::node& node, const toml::table& t,
                 const toml::node* looks_node, const Campaign& c, Campaign::Adaptive& a);

}  // namespace

const std::vector<std::string>& adaptive_table_ids() {
  static const std::vector<std::string> ids = {"global",    "phases", "hidden",  "hidden-history",
                                               "neglected", "viewed", "aligned", "agents"};
  return ids;
}

Campaign::Adaptive parse_adaptive(const toml::table& root, const std::string& source,
                                  const Campaign& c) {
  Campaign::Adaptive a;
  const toml::node* node = root.get("adaptive");
  if (!node) return a;
  const toml::table* t = node->as_table();
  if (!t) fail(source, *node, "adaptive", "expected a table [adaptive]");
  a.present = true;
  if (!c.trains())
    fail(source, *node, "adaptive", "a world sweep trains nothing to adapt: remove [adaptive]");
  const int max_seeds = static_cast<int>(c.seeds.size());
  const toml::node* looks_node = nullptr;
  for (auto&& [k, v] : *t) {
    const std::string name(k.str());
    const std::string key = "adaptive." + name;
    if (name == "lr") {
      a.halving = text_of(source, v, key, {"halving", "fixed"}) == "halving";
      if (a.halving && c.lr.size() < 2)
        fail(source, v, key,
             "halving needs at least two rates in grid.lr, the grid has " +
                 std::to_string(c.lr.size()));
    } else if (name == "seeds") {
      a.sequential = text_of(source, v, key, {"sequential", "fixed"}) == "sequential";
    } else if (name == "rung_seeds") {
      const int64_t n = int_of(source, v, key);
      if (n < 2 || n > max_seeds)
        fail(source, v, key,
             "must be in [2, " + std::to_string(max_seeds) +
                 "] (a rate's mean needs two seeds; the grid has " + std::to_string(max_seeds) +
                 "), got " + std::to_string(n));
      a.rung_seeds = static_cast<int>(n);
    } else if (name == "looks") {
      looks_node = &v;
      a.looks = parse_looks(source, v, key, max_seeds);
    } else if (name == "spending") {
      a.spending = text_of(source, v, key, {"obrien-fleming", "pocock"});
    } else if (name == "futility") {
      const auto f = v.value<double>();
      if (!f || !v.is_number()) fail(source, v, key, "expected a number");
      if (!(*f >= 0 && *f < 1))
        fail(source, v, key,
             "a conditional-power threshold must be in [0, 1), got " + json(*f).dump());
      a.futility = *f;
    } else if (name == "tables") {
      const toml::array* arr = v.as_array();
      if (!arr || arr->empty()) fail(source, v, key, "expected a non-empty array of table ids");
      for (const toml::node& x : *arr) {
        const std::string id = text_of(source, x, key, adaptive_table_ids());
        if (std::find(a.tables.begin(), a.tables.end(), id) == a.tables.end())
          a.tables.push_back(id);
      }
      std::sort(a.tables.begin(), a.tables.end());
    } else {
      fail(source, v, key,
           "unknown key (known: lr, seeds, rung_seeds, looks, spending, futility, tables)");
    }
  }
  check_rules(source, *node, *t, looks_node, c, a);
  return a;
}

namespace {
// The checks that relate the keys to each other and to the grid.
void check_rules(const std::string& source, const toml::node& node, const toml::table& t,
                 const toml::node* looks_node, const Campaign& c, Campaign::Adaptive& a) {
  const int max_seeds = static_cast<int>(c.seeds.size());
  const bool has_pair = std::count(c.archs.begin(), c.archs.end(), "bel") &&
                        std::count(c.archs.begin(), c.archs.end(), "nobel");
  if (a.sequential && !has_pair)
    fail(source, node, "adaptive.seeds",
         "sequential seeds test BEL - NoBEL cells, and grid.arch has no bel/nobel pair");
  if (a.sequential) {
    if (a.looks.empty()) {
      // Thirds of the maximum by default (6, 12, 18 for the paper's 18 seeds).
      for (int k = 1; k <= 3; ++k) {
        const int n = std::max(2, static_cast<int>(std::lround(max_seeds * k / 3.0)));
        if (a.looks.empty() || n > a.looks.back()) a.looks.push_back(n);
      }
    }
    if (a.looks.back() != max_seeds)
      fail(source, looks_node ? *looks_node : node, "adaptive.looks",
           "the last look must be the maximum, the " + std::to_string(max_seeds) +
               " seeds of grid.seed, got " + std::to_string(a.looks.back()));
  } else if (looks_node) {
    fail(source, *looks_node, "adaptive.looks", "looks need seeds = \"sequential\"");
  }
  if (!a.halving && t.contains("rung_seeds"))
    fail(source, *t.get("rung_seeds"), "adaptive.rung_seeds", "rung_seeds needs lr = \"halving\"");
}
}  // namespace

json adaptive_to_json(const Campaign::Adaptive& a) {
  return {{"lr", a.halving ? "halving" : "fixed"},
          {"seeds", a.sequential ? "sequential" : "fixed"},
          {"rung_seeds", a.rung_seeds},
          {"looks", a.looks},
          {"spending", a.spending},
          {"futility", a.futility},
          {"tables", a.tables}};
}

Campaign::Adaptive adaptive_from_json(const json& j) {
  try {
    Campaign::Adaptive a;
    a.present = true;
    a.halving = j.at("lr").get<std::string>() == "halving";
    a.sequential = j.at("seeds").get<std::string>() == "sequential";
    a.rung_seeds = j.at("rung_seeds").get<int>();
    a.looks = j.at("looks").get<std::vector<int>>();
    a.spending = j.at("spending").get<std::string>();
    a.futility = j.at("futility").get<double>();
    a.tables = j.at("tables").get<std::vector<std::string>>();
    return a;
  } catch (const json::exception& e) {
    throw InputError(std::string("adaptive: malformed spec: ") + e.what());
  }
}

}  // namespace tom::coord
