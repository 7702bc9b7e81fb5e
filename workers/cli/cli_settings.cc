#include "workers/cli/cli_settings.h"

#include <cctype>
#include <cerrno>
#include <cstdlib>
#include <optional>
#include <stdexcept>

#include "coordinator/campaign/campaign.h"
#include "sim/base/error.h"

namespace tom::workers {

using nlohmann::json;

std::string option_name(const std::string& key) {
  std::string out = "--" + key;
  for (char& c : out)
    if (c == '_') c = '-';
  return out;
}

std::string option_value_text(const json& v) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_array()) {
    std::string out;
    for (const json& e : v) out += (out.empty() ? "" : ",") + option_value_text(e);
    return out;
  }
  return v.dump();
}

namespace {

// One value of `spec`'s type (an element's, for a list) from its text.
json parse_value(const SettingSpec& spec, const std::string& option, const std::string& text) {
  const char* begin = text.c_str();
  char* end = nullptr;
  errno = 0;
  switch (spec.type) {
    case SettingType::kInt:
    case SettingType::kIntList: {
      // Plain decimal digits, an optional '-', no leading zero: strtoull
      // would take " -1" as 2^64-1, "+1" and " 5" as numbers.
      const size_t digits = text.size() > 1 && text[0] == '-' ? 1 : 0;
      if (text.size() == digits ||
          text.find_first_not_of("0123456789", digits) != std::string::npos ||
          (text[digits] == '0' && text.size() > digits + 1))
        throw InputError(option + ": expected an integer in decimal digits, got '" + text + "'");
      if (text[0] != '-') {
        const unsigned long long u = std::strtoull(begin, &end, 10);
        if (*end == '\0' && errno == 0) return json(u);
      } else {
        const long long i = std::strtoll(begin, &end, 10);
        if (text.size() > 1 && *end == '\0' && errno == 0) return json(i);
      }
      throw InputError(option + ": expected an integer, got '" + text + "'");
    }
    case SettingType::kFloat: {
      const double d = std::strtod(begin, &end);
      if (text.empty() || std::isspace(static_cast<unsigned char>(text[0])) || *end != '\0' ||
          errno != 0)
        throw InputError(option + ": expected a number, got '" + text + "'");
      return json(d);
    }
    case SettingType::kBool:
    case SettingType::kString:
      break;
  }
  return json(text);
}

}  // namespace

CLI::Option* SettingOptions::add(CLI::App* cmd, const std::vector<SettingSpec>& table,
                                 const std::string& name, const std::string& note, bool as_list) {
  const SettingSpec* spec = find_setting(table, name);
  if (!spec) throw std::logic_error("no setting '" + name + "' for option " + option_name(name));
  Entry& e = entries_.emplace_back();
  e.spec = spec;
  e.flag = spec->type == SettingType::kBool;
  e.list = as_list || spec->type == SettingType::kIntList;
  std::string help = std::string(spec->help) + "; " + setting_domain_text(*spec, false);
  if (as_list) help += " each";
  if (!note.empty()) help += "; " + note;
  const std::string opt = option_name(name);
  if (e.flag) {
    help += "; default: " + option_value_text(spec->fallback);
    e.option = cmd->add_flag(opt + ",!--no-" + opt.substr(2), e.on, help);
    return e.option;
  }
  e.option = cmd->add_option(opt, e.text, help);
  e.option->type_name(spec->type == SettingType::kFloat    ? "FLOAT"
                      : spec->type == SettingType::kString ? "TEXT"
                                                           : "INT");
  if (e.list)
    e.option->delimiter(',');
  else
    e.option->expected(1);
  if (!spec->fallback.is_null()) e.option->default_str(option_value_text(spec->fallback));
  return e.option;
}

json SettingOptions::given() const {
  json out = json::object();
  for (const Entry& e : entries_) {
    if (e.option->count() == 0) continue;
    const std::string opt = option_name(e.spec->name);
    // The table's range and choices, as a campaign file gets them: the
    // option's help states them, so a value outside them is refused here.
    auto checked = [&](json v, const std::string& text) {
      std::optional<std::string> why = check_setting(*e.spec, v);
      if (!why && v.is_number()) why = coord::trainer_float_problem(*e.spec, v.get<double>());
      if (why) throw InputError(opt + " " + text + ": " + *why);
      return v;
    };
    if (e.flag) {
      out[e.spec->name] = e.on;
    } else if (e.list) {
      json list = json::array();
      std::string all;
      for (const std::string& t : e.text) {
        all += (all.empty() ? "" : ",") + t;
        const json v = parse_value(*e.spec, opt, t);
        list.push_back(e.spec->type == SettingType::kIntList ? v : checked(v, t));
      }
      out[e.spec->name] = e.spec->type == SettingType::kIntList ? checked(list, all) : list;
    } else {
      out[e.spec->name] = checked(parse_value(*e.spec, opt, e.text.back()), e.text.back());
    }
  }
  return out;
}

json SettingOptions::value(const std::string& name) const {
  const json g = given();
  if (g.contains(name)) return g[name];
  for (const Entry& e : entries_)
    if (name == e.spec->name) return e.spec->fallback;
  throw std::logic_error("no option for setting '" + name + "'");
}

void retire_option(CLI::App* cmd, const std::string& old, const std::string& now,
                   bool takes_value) {
  const std::string why = old + " is now " + now;
  if (takes_value)
    cmd->add_option_function<std::string>(
           old, [why](const std::string&) { throw InputError(why); }, why)
        ->group("");
  else
    cmd->add_flag_function(
           old, [why](int64_t) { throw InputError(why); }, why)
        ->group("");
}

}  // namespace tom::workers
