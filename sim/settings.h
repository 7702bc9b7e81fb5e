// The simulator's settings table: every setting of the actor, the maps and the
// view that a campaign can give ([planner], [map], [view]), with defaults taken
// from the structs of sim/. settings_to_json / settings_from_json (the dataset
// header) and the campaign parser read it. Pure; thread-safe.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "sim/dataset.h"
#include "sim/setting_spec.h"

namespace tom::sim {

// In campaign order: [planner] (planner and episode settings, the dataset sizes
// simulations, trajectories and test_maps), [map], [view].
const std::vector<SettingSpec>& settings_table();

// Sets the field of `s` that setting `name` of settings_table() is stored in
// from `v`. Returns false if `name` is no such field (test_maps, an unknown
// name). Throws InputError "<where>: key '<name>' has the wrong type (...)" if
// `v` is not of the setting's type; ranges are validate()'s.
bool set_setting(DatasetSettings& s, const std::string& name, const nlohmann::json& v,
                 const std::string& where);

// The dataset header's "map", "view", "planner" and "episode" objects of `s`
// (docs/formats.md), and the reading of one of them (`header`) into `s`:
// absent keys keep their value; throws InputError "<where>: unknown key 'k'"
// or the wrong-type error of set_setting.
nlohmann::json header_sections(const DatasetSettings& s);
void read_header_section(DatasetSettings& s, const char* header, const nlohmann::json& j,
                         const std::string& where);

}  // namespace tom::sim
