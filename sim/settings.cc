#include "sim/settings.h"

#include <limits>

#include "sim/base/error.h"

namespace tom::sim {

using nlohmann::json;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// One setting with the place it has in DatasetSettings and in the dataset
// header ("settings" object: sub-object `header`, or none).
struct Key {
  SettingSpec spec;
  const char* header;  // "map", "view", "planner", "episode"; nullptr: not in a sub-object
  json (*get)(const DatasetSettings&);
  void (*set)(DatasetSettings&, const json&);  // nullptr: not a DatasetSettings field
};

// Accessors of a plain field of DatasetSettings.
#define TOM_FIELD(member)                                  \
  [](const DatasetSettings& d) { return json(d.member); }, \
      [](DatasetSettings& d, const json& v) { v.get_to(d.member); }

const std::vector<Key>& keys() {
  using T = SettingType;
  static const std::vector<Key> k = {
      {setting("planner", "simulations", T::kInt,
               "POMCP simulations per step of the training actor (the test actors: "
               "grid.test_agents)")
           .range(1, 1e7),
       nullptr, TOM_FIELD(planner.simulations)},
      {setting("planner", "trajectories", T::kInt, "trajectories per map and actor").range(1, 1e5),
       nullptr, TOM_FIELD(trajectories)},
      {setting("planner", "test_maps", T::kInt, "maps of the test set")
           .range(1, 1e5)
           .by_default(10),
       nullptr, nullptr, nullptr},
      {setting("planner", "discount", T::kFloat, "POMCP discount").range(0, 1, true), "planner",
       TOM_FIELD(planner.discount)},
      {setting("planner", "depth", T::kInt, "POMCP search depth").range(1, 1e5), "planner",
       TOM_FIELD(planner.depth)},
      {setting("planner", "exploration", T::kFloat, "UCB1 exploration constant (the reward range)")
           .range(0, kInf),
       "planner", TOM_FIELD(planner.exploration)},
      {setting("planner", "step_reward", T::kFloat, "reward of a step"), "planner",
       TOM_FIELD(planner.step_reward)},
      {setting("planner", "goal_reward", T::kFloat,
               "reward of the step that reaches the target (replaces the step reward)"),
       "planner", TOM_FIELD(planner.goal_reward)},
      {setting("planner", "rollout", T::kString, "rollout policy of POMCP")
           .one_of({"toward-sample", "random"}),
       "planner", [](const DatasetSettings& d) { return json(rollout_name(d.planner.rollout)); },
       [](DatasetSettings& d, const json& v) {
         d.planner.rollout = parse_rollout(v.get<std::string>());
       }},
      {setting("planner", "toward_probability", T::kFloat,
               "toward-sample rollouts: probability of a step toward the sampled target")
           .range(0, 1),
       "planner", TOM_FIELD(planner.toward_probability)},
      {setting("planner", "step_cap", T::kInt, "steps after which an episode ends unreached")
           .range(1, 1e6),
       "episode", TOM_FIELD(episode.step_cap)},
      {setting("planner", "detection", T::kFloat,
               "probability that the target is seen when it is in view")
           .range(0, 1, true),
       "episode", TOM_FIELD(episode.detection)},
      {setting("planner", "pad_to", T::kInt,
               "0: an episode ends at the target; L >= step_cap: a fixed horizon of L steps, "
               "the actor staying on the target it reached")
           .range(0, kMaxPadTo)
           .omitted_at_default(),
       "episode", TOM_FIELD(episode.pad_to)},
      {setting("map", "width", T::kInt, "map width, walls included").range(3, 1000), "map",
       TOM_FIELD(map.width)},
      {setting("map", "height", T::kInt, "map height, walls included").range(3, 1000), "map",
       TOM_FIELD(map.height)},
      {setting("map", "min_segments", T::kInt, "fewest straight interior wall segments")
           .range(0, 1000),
       "map", TOM_FIELD(map.min_segments)},
      {setting("map", "max_segments", T::kInt, "most straight interior wall segments")
           .range(0, 1000),
       "map", TOM_FIELD(map.max_segments)},
      {setting("map", "min_segment_length", T::kInt, "shortest wall segment").range(1, 1000), "map",
       TOM_FIELD(map.min_segment_length)},
      {setting("map", "max_segment_length", T::kInt, "longest wall segment").range(1, 1000), "map",
       TOM_FIELD(map.max_segment_length)},
      {setting("map", "min_columns", T::kInt, "fewest single-cell interior walls").range(0, 1000),
       "map", TOM_FIELD(map.min_columns)},
      {setting("map", "max_columns", T::kInt, "most single-cell interior walls").range(0, 1000),
       "map", TOM_FIELD(map.max_columns)},
      {setting("map", "min_free_fraction", T::kFloat, "least share of free interior cells")
           .range(0, 1, true),
       "map", TOM_FIELD(map.min_free_fraction)},
      {setting("view", "radius", T::kInt, "view radius (2: the paper's 5x5 view)").range(0, 1000),
       "view", TOM_FIELD(view.radius)},
      {setting("view", "occlusion", T::kBool, "walls block the line of sight"), "view",
       TOM_FIELD(view.occlusion)},
  };
  return k;
}

#undef TOM_FIELD

const Key* find_key(const std::string& name) {
  return find_named(keys(), name);
}

}  // namespace

const std::vector<SettingSpec>& settings_table() {
  static const std::vector<SettingSpec> t = specs_with_defaults(keys(), DatasetSettings{});
  return t;
}

bool set_setting(DatasetSettings& s, const std::string& name, const json& v,
                 const std::string& where) {
  const Key* k = find_key(name);
  if (!k || !k->set) return false;
  if (!setting_type_ok(k->spec, v))
    throw InputError(where + ": key '" + name + "' has the wrong type (" + v.type_name() + ")");
  k->set(s, v);
  return true;
}

// The dataset header's sub-objects, written and read through the table.
json header_sections(const DatasetSettings& s) {
  json out = {{"map", json::object()},
              {"view", json::object()},
              {"planner", json::object()},
              {"episode", json::object()}};
  for (const Key& k : keys())
    if (k.header && k.get) {
      json v = k.get(s);
      if (k.spec.omit_default && v == k.get(DatasetSettings{})) continue;
      out[k.header][k.spec.name] = std::move(v);
    }
  return out;
}

void read_header_section(DatasetSettings& s, const char* header, const json& j,
                         const std::string& where) {
  if (!j.is_object()) throw InputError(where + ": expected an object");
  for (auto it = j.begin(); it != j.end(); ++it) {
    const Key* k = find_key(it.key());
    if (!k || !k->header || std::string(k->header) != header)
      throw InputError(where + ": unknown key '" + it.key() + "'");
    set_setting(s, it.key(), it.value(), where);
    if (const auto why = check_setting(k->spec, it.value()))
      throw InputError(where + ": key '" + it.key() + "' " + *why);
  }
}

}  // namespace tom::sim
