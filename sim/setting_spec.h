// The shape of a settings table: one entry per setting a user can give, with
// its one spelling, type, default, admissible range and help text. sim
// (sim::settings_table) and sps (sps::settings_table) each own one; campaign
// parsing (coordinator/campaign/campaign_parser.cc), the dataset header, the trainer's JSON and
// docs/campaigns.md are all driven by them. Torch-free; everything here is
// pure and thread-safe.
#pragma once

#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace tom {

enum class SettingType { kInt, kFloat, kBool, kString, kIntList };

struct SettingSpec {
  const char* section = "";  // the campaign table that holds it: planner, map, view, training
  const char* name = "";     // the one spelling, in campaigns, JSON and dataset headers
  SettingType type = SettingType::kInt;
  nlohmann::json fallback;  // the default; null when there is none (e.g. reg_preset)
  double lo = -std::numeric_limits<double>::infinity();  // numbers; elements of int lists
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false;              // true: the value must be > lo (else >= lo)
  std::vector<std::string> choices;  // admissible strings (empty: any)
  const char* help = "";
  bool in_campaign = true;             // false: set elsewhere (a grid axis, the worker)
  std::vector<std::string> old_names;  // former spellings, refused naming `name`
  bool hi_open = false;                // true: the value must be < hi (else <= hi)
  // A setting added after datasets and campaigns were written: left out of
  // dataset headers, job descriptors and campaign specs while at its default,
  // so that everything written before keeps its bytes and ids.
  bool omit_default = false;

  // Modifiers for building a table entry by entry (see setting()).
  SettingSpec& range(double low, double high, bool low_open = false, bool high_open = false) {
    lo = low;
    hi = high;
    lo_open = low_open;
    hi_open = high_open;
    return *this;
  }
  SettingSpec& one_of(std::vector<std::string> values) {
    choices = std::move(values);
    return *this;
  }
  SettingSpec& by_default(nlohmann::json v) {
    fallback = std::move(v);
    return *this;
  }
  SettingSpec& outside_campaigns() {
    in_campaign = false;
    return *this;
  }
  SettingSpec& omitted_at_default() {
    omit_default = true;
    return *this;
  }
  SettingSpec& formerly(std::string old) {
    old_names.push_back(std::move(old));
    return *this;
  }
};

// An entry without range, choices or default (the modifiers above add them).
inline SettingSpec setting(const char* section, const char* name, SettingType type,
                           const char* help) {
  SettingSpec s;
  s.section = section;
  s.name = name;
  s.type = type;
  s.help = help;
  return s;
}

// True if `v` has the JSON type of `s` (ranges aside).
bool setting_type_ok(const SettingSpec& s, const nlohmann::json& v);

// "an integer", "a number", "true or false", "a string", "an array of integers".
const char* setting_type_text(SettingType t);

// Why `v` is not an admissible value of `s` ("expected an integer, got a
// string", "must be >= 1, got 0", "unknown value \"x\" (valid: a, b)", "values
// must be strictly increasing"), or nullopt if it is. Integers are admitted
// where a number is expected.
std::optional<std::string> check_setting(const SettingSpec& s, const nlohmann::json& v);

// A library's table from its keys (structs with a `spec` and a getter `get`
// of its settings struct, null for a key that is no field): each spec in
// order, its fallback read from `defaults` where the spec has none.
template <class Key, class Settings>
std::vector<SettingSpec> specs_with_defaults(const std::vector<Key>& keys,
                                             const Settings& defaults) {
  std::vector<SettingSpec> out;
  for (const Key& k : keys) {
    out.push_back(k.spec);
    if (out.back().fallback.is_null() && k.get) out.back().fallback = k.get(defaults);
  }
  return out;
}

// The key of `keys` whose spec is named `name`, or nullptr.
template <class Key>
const Key* find_named(const std::vector<Key>& keys, const std::string& name) {
  for (const Key& k : keys)
    if (name == k.spec.name) return &k;
  return nullptr;
}

// The entry named `name` (nullptr if none); the entry that `name` is a former
// spelling of (nullptr if none).
const SettingSpec* find_setting(const std::vector<SettingSpec>& table, const std::string& name);
const SettingSpec* renamed_setting(const std::vector<SettingSpec>& table, const std::string& name);

// The values `s` admits, as docs/campaigns.md and --help show them: "integer
// in [1, 100]", "float ≥ 0", "bool", "array of integers in [1, 1000000],
// strictly increasing", and the choices (`"a"`, `"b"` in markdown, else "one
// of a, b").
std::string setting_domain_text(const SettingSpec& s, bool markdown);

// A bound as a reader expects it: whole numbers without a fraction ("0", "1e+06"
// stays as nlohmann prints other values).
std::string bound_text(double b);

}  // namespace tom
