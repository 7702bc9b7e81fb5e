// Declarations shared by the campaign files (campaign*.cc) only: the setting
// registry, message helpers and grid arithmetic. Not a public header.
#pragma once

#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "coordinator/campaign/campaign.h"
#include "sim/setting_spec.h"

namespace tom::coord::campaign_detail {

using nlohmann::json;

constexpr double kInf = std::numeric_limits<double>::infinity();

// Setting types as the campaign parser names them.
using Kind = SettingType;
using Setting = SettingSpec;

// Every setting a campaign may give: the simulator's table ([planner], [map],
// [view]) and the trainer's ([training]), as sim/ and sps/ define them.
// Built once; thread-safe.
const std::vector<Setting>& registry();

// The registry's entry for `name` (in `section`), nullptr if none.
const Setting* find_setting(const std::string& name);
const Setting* find_setting(const std::string& section, const std::string& name);

// The message for a former spelling of a setting (nullopt if `name` is none).
std::optional<std::string> renamed(const std::string& name);

// The trainer's entry for a [bound] key (window, distractors, a reading...).
const SettingSpec* sps_spec(const std::string& name);

// Defaults of the sim-side sections, from the simulator's table.
json section_defaults(const std::string& section);

std::string join(const std::vector<std::string>& v, const char* sep = ", ");

// `message` with every `text` in it echoed as echo_text(text): for messages
// made by others (toml++, sps) that quote a value whole.
std::string echoed_in(std::string message, const std::string& text);

// toml++'s message for a redefined key, without its garbled quote of the key;
// the key as written on `line` in *key (see campaign.cc).
std::string without_echoed_key(const std::string& what, const std::string& text, uint32_t line,
                               std::string* key);

// nullopt if `c` names a condition the trainer and the bound both read;
// otherwise why not.
std::optional<std::string> condition_problem(const std::string& c);

uint64_t saturating_mul(uint64_t a, uint64_t b);
uint64_t saturating_add(uint64_t a, uint64_t b);

// How many points world_points(c) has, from the axis sizes alone, saturating
// at UINT64_MAX. O(number of axes).
uint64_t world_point_count(const Campaign& c);

// The group of a setting for the checks that relate several settings (see
// campaign.cc).
std::string check_group(const std::string& setting);

}  // namespace tom::coord::campaign_detail
