// The canonical spec of a campaign, its hash, campaign_from_spec and
// diff_specs.
#include <algorithm>
#include <string>
#include <vector>

#include "coordinator/campaign/adaptive_spec.h"
#include "coordinator/campaign/campaign.h"
#include "coordinator/campaign/campaign_internal.h"
#include "sim/base/error.h"
#include "sim/dataset.h"

namespace tom::coord {

using namespace campaign_detail;

namespace {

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
