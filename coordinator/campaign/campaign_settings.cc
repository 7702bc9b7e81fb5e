// The settings a campaign may give: the registry of the simulator's and the
// trainer's tables, their defaults, sections and markdown.
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "coordinator/campaign/campaign.h"
#include "coordinator/campaign/campaign_internal.h"
#include "sim/settings.h"
#include "sps/api.h"

namespace tom::coord::campaign_detail {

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

// The message for a former spelling of a setting (nullopt if `name` is none).
std::optional<std::string> renamed(const std::string& name) {
  const Setting* s = renamed_setting(registry(), name);
  if (!s) return std::nullopt;
  return std::string("renamed: write ") + s->section + "." + s->name + " (the trainer's name)";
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

}  // namespace tom::coord::campaign_detail

namespace tom::coord {

using namespace campaign_detail;

std::string setting_section(const std::string& name) {
  const Setting* s = find_setting(name);
  return s ? s->section : "";
}

std::optional<std::string> trainer_float_problem(const SettingSpec& s, double v) {
  constexpr double kMax = std::numeric_limits<float>::max();
  if (s.type != SettingType::kFloat || s.section != std::string("training") || !std::isfinite(v) ||
      std::abs(v) <= kMax)
    return std::nullopt;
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

std::vector<std::string> setting_names(const std::string& section) {
  std::vector<std::string> out;
  for (const Setting& s : registry())
    if (section == s.section) out.emplace_back(s.name);
  return out;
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

}  // namespace tom::coord
