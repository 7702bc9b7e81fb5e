// The [adaptive] table of a campaign file (docs/campaigns.md, "Adaptive
// campaigns"): parsed and checked against the grid it adapts, and its
// canonical JSON. Private to tom_campaign (campaign.cc is its one caller).
#pragma once

#include <string>

#include <toml++/toml.h>
#include <nlohmann/json.hpp>

#include "coordinator/campaign/campaign.h"

namespace tom::coord {

// The table ids a campaign may name in adaptive.tables (coordinator/analysis/tables.h).
const std::vector<std::string>& adaptive_table_ids();

// Reads root's [adaptive] table (absent: present = false) against the grid of
// `c` (already parsed). Throws InputError "SOURCE:LINE: key 'adaptive.KEY':
// what" for an unknown key, a wrong type, a rule that cannot work (one rate
// to halve, a look above the grid's seeds, no bel/nobel pair to test, a world
// sweep). Pure.
Campaign::Adaptive parse_adaptive(const toml::table& root, const std::string& source,
                                  const Campaign& c);

// Canonical form (every key, defaults filled) and back; adaptive_from_json
// throws InputError on a malformed object.
nlohmann::json adaptive_to_json(const Campaign::Adaptive& a);
Campaign::Adaptive adaptive_from_json(const nlohmann::json& j);

}  // namespace tom::coord
