#include "sim/setting_spec.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace tom {

using nlohmann::json;

const char* setting_type_text(SettingType t) {
  switch (t) {
    case SettingType::kInt:
      return "an integer";
    case SettingType::kFloat:
      return "a number";
    case SettingType::kBool:
      return "true or false";
    case SettingType::kString:
      return "a string";
    case SettingType::kIntList:
      return "an array of integers";
  }
  return "?";
}

std::string bound_text(double b) {
  return b == std::floor(b) && std::abs(b) < 1e15 ? std::to_string(static_cast<int64_t>(b))
                                                  : json(b).dump();
}

std::string setting_domain_text(const SettingSpec& s, bool markdown) {
  auto range = [&](const char* what) {
    const bool lo = std::isfinite(s.lo), hi = std::isfinite(s.hi);
    std::string t = what;
    if (lo && hi)
      t += std::string(" in ") + (s.lo_open ? "(" : "[") + bound_text(s.lo) + ", " +
           bound_text(s.hi) + (s.hi_open ? ")" : "]");
    else if (lo)
      t += std::string(s.lo_open ? " > " : " ≥ ") + bound_text(s.lo);
    else if (hi)
      t += std::string(s.hi_open ? " < " : " ≤ ") + bound_text(s.hi);
    return t;
  };
  switch (s.type) {
    case SettingType::kInt:
      return range("integer");
    case SettingType::kFloat:
      return range("float");
    case SettingType::kBool:
      return "bool";
    case SettingType::kString: {
      if (s.choices.empty()) return "string";
      const char* open = markdown ? "`\"" : "";
      const char* close = markdown ? "\"`" : "";
      std::string t;
      for (const auto& c : s.choices) t += (t.empty() ? "" : ", ") + (open + c) + close;
      return markdown ? t : "one of " + t;
    }
    case SettingType::kIntList:
      return range("array of integers") + ", strictly increasing";
  }
  return "";
}

namespace {

// Why `v` (shown as `shown`) is outside the range of `s`, or nullopt if inside.
std::optional<std::string> check_number(const SettingSpec& s, double v, const std::string& shown) {
  if (!std::isfinite(v)) return "must be a finite number";
  if (s.lo_open ? !(v > s.lo) : !(v >= s.lo))
    return std::string("must be ") + (s.lo_open ? "> " : ">= ") + bound_text(s.lo) + ", got " +
           shown;
  if (s.hi_open ? !(v < s.hi) : !(v <= s.hi))
    return std::string("must be ") + (s.hi_open ? "< " : "<= ") + bound_text(s.hi) + ", got " +
           shown;
  return std::nullopt;
}

}  // namespace

bool setting_type_ok(const SettingSpec& s, const json& v) {
  switch (s.type) {
    case SettingType::kInt:
      return v.is_number_integer();
    case SettingType::kFloat:
      return v.is_number();
    case SettingType::kBool:
      return v.is_boolean();
    case SettingType::kString:
      return v.is_string();
    case SettingType::kIntList:
      if (!v.is_array()) return false;
      for (const json& e : v)
        if (!e.is_number_integer()) return false;
      return true;
  }
  return false;
}

std::optional<std::string> check_setting(const SettingSpec& s, const json& v) {
  const std::string wrong = std::string("expected ") + setting_type_text(s.type) + ", got " +
                            (v.is_number_integer() ? "an integer" : v.type_name());
  switch (s.type) {
    case SettingType::kInt:
      if (!v.is_number_integer()) return wrong;
      return check_number(s, v.get<double>(), v.dump());
    case SettingType::kFloat:
      if (!v.is_number()) return wrong;
      return check_number(s, v.get<double>(), v.dump());
    case SettingType::kBool:
      if (!v.is_boolean()) return wrong;
      return std::nullopt;
    case SettingType::kString: {
      if (!v.is_string()) return wrong;
      const std::string x = v.get<std::string>();
      if (s.choices.empty() || std::find(s.choices.begin(), s.choices.end(), x) != s.choices.end())
        return std::nullopt;
      std::string list;
      for (const auto& c : s.choices) list += (list.empty() ? "" : ", ") + c;
      return "unknown value \"" + x + "\" (valid: " + list + ")";
    }
    case SettingType::kIntList: {
      if (!v.is_array()) return wrong;
      for (size_t i = 0; i < v.size(); ++i) {
        if (!v[i].is_number_integer()) return wrong;
        if (auto why = check_number(s, v[i].get<double>(), v[i].dump())) return why;
        if (i > 0 && v[i].get<int64_t>() <= v[i - 1].get<int64_t>())
          return "values must be strictly increasing";
      }
      return std::nullopt;
    }
  }
  return std::nullopt;
}

const SettingSpec* find_setting(const std::vector<SettingSpec>& table, const std::string& name) {
  for (const SettingSpec& s : table)
    if (name == s.name) return &s;
  return nullptr;
}

const SettingSpec* renamed_setting(const std::vector<SettingSpec>& table, const std::string& name) {
  for (const SettingSpec& s : table)
    if (std::find(s.old_names.begin(), s.old_names.end(), name) != s.old_names.end()) return &s;
  return nullptr;
}

}  // namespace tom
