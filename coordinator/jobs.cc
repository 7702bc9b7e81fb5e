#include "coordinator/jobs.h"

#include <map>
#include <set>
#include <utility>

#include "sim/error.h"
#include "sim/rng.h"

namespace tom::coord {

using nlohmann::json;
using sim::InputError;

const char* kind_name(JobKind k) {
  switch (k) {
    case JobKind::kPlan:
      return "plan";
    case JobKind::kTrain:
      return "train";
    case JobKind::kBound:
      return "bound";
  }
  return "plan";
}

JobKind parse_kind(const std::string& name) {
  if (name == "plan") return JobKind::kPlan;
  if (name == "train") return JobKind::kTrain;
  if (name == "bound") return JobKind::kBound;
  throw InputError("unknown job kind '" + name + "' (valid: plan, train, bound)");
}

std::string job_id(const json& descriptor) {
  return json_hash(descriptor);
}

uint64_t map_set_seed(uint64_t root_seed, sim::Split split) {
  return sim::derive_seed(root_seed, static_cast<uint64_t>(split));
}

uint64_t test_map_set_seed(uint64_t root_seed, int index) {
  const uint64_t own = map_set_seed(root_seed, sim::Split::kTest);
  return index == 0 ? own : sim::derive_seed(own, static_cast<uint64_t>(index));
}

namespace {

// Keys of the planner object in a planner descriptor (everything in [planner]
// that shapes a dataset's trajectories; simulations, trajectories and
// test_maps have their own places).
bool is_dataset_key(const std::string& k) {
  return k != "simulations" && k != "trajectories" && k != "test_maps";
}

json plan_descriptor(const json& planner, const json& map, const json& view, const char* split,
                     int maps, uint64_t seed, int simulations) {
  json p = json::object();
  for (auto it = planner.begin(); it != planner.end(); ++it)
    if (is_dataset_key(it.key())) p[it.key()] = it.value();
  p["map"] = map;
  p["view"] = view;
  return {{"kind", "plan"},
          {"split", split},
          {"maps", maps},
          {"seed", seed},
          {"simulations", simulations},
          {"trajectories", planner.at("trajectories")},
          {"planner", p}};
}

std::string short_number(const json& v) {
  return v.is_string() ? v.get<std::string>() : v.dump();
}

}  // namespace

uint64_t job_count_bound(const Campaign& c) {
  auto mul = [](uint64_t a, uint64_t b) {
    if (a != 0 && b > UINT64_MAX / a) return UINT64_MAX;
    return a * b;
  };
  auto add = [](uint64_t a, uint64_t b) { return a > UINT64_MAX - b ? UINT64_MAX : a + b; };
  uint64_t points = c.maps.size();  // grid points of the planner: maps x extra axes
  for (const auto& [n, vals] : c.axes) points = mul(points, vals.size());
  const uint64_t per_point =
      add(add(c.test_agents.size(), 1), mul(mul(c.archs.size(), c.lr.size()), c.seeds.size()));
  return mul(points, per_point);
}

void check_job_count(const Campaign& c, uint64_t max_jobs) {
  const uint64_t n = job_count_bound(c);
  if (max_jobs > 0 && n > max_jobs)
    throw InputError(c.source + ": campaign '" + c.name + "' expands to up to " +
                     (n == UINT64_MAX ? std::string("more than 2^64") : std::to_string(n)) +
                     " jobs, more than --max-jobs " + std::to_string(max_jobs) +
                     "; shrink the grid or raise --max-jobs");
}

std::vector<Job> expand_jobs(const Campaign& c, uint64_t max_jobs) {
  check_job_count(c, max_jobs);
  std::vector<std::string> axis_names;
  for (const auto& [n, vals] : c.axes) axis_names.push_back(n);

  std::vector<Job> tests, trains, trainers;
  std::set<std::string> seen;
  auto add_plan = [&](std::vector<Job>& list, json d) {
    Job j;
    j.id = job_id(d);
    j.kind = JobKind::kPlan;
    j.descriptor = std::move(d);
    if (seen.insert(j.id).second) list.push_back(j);
    return j.id;
  };

  const uint64_t train_seed = map_set_seed(c.root_seed, sim::Split::kTrain);
  const uint64_t test_seed = map_set_seed(c.root_seed, sim::Split::kTest);

  for (int maps : c.maps) {
    std::vector<size_t> idx(axis_names.size(), 0);
    for (;;) {
      // Settings of this point of the extra axes.
      json planner = c.planner, map = c.map, view = c.view, training = c.training;
      json extras = json::object();
      for (size_t i = 0; i < axis_names.size(); ++i) {
        const std::string& n = axis_names[i];
        const json& v = c.axes.at(n)[idx[i]];
        extras[n] = v;
        const std::string s = setting_section(n);
        if (s == "planner") planner[n] = v;
        if (s == "map") map[n] = v;
        if (s == "view") view[n] = v;
      }
      std::vector<std::string> test_ids;
      for (int agents : c.test_agents)
        test_ids.push_back(add_plan(
            tests, plan_descriptor(planner, map, view, "test", planner.at("test_maps").get<int>(),
                                   test_seed, agents)));
      const std::string train_id =
          add_plan(trains, plan_descriptor(planner, map, view, "train", maps, train_seed,
                                           planner.at("simulations").get<int>()));
      for (const std::string& arch : c.archs)
        for (double lr : c.lr)
          for (uint64_t seed : c.seeds) {
            json d = {{"kind", "train"},
                      {"arch", arch},
                      {"lr", lr},
                      {"seed", seed},
                      {"maps", maps},
                      {"train_dataset", train_id},
                      {"test_datasets", test_ids},
                      {"training", training}};
            for (auto it = extras.begin(); it != extras.end(); ++it) d[it.key()] = it.value();
            Job j;
            j.id = job_id(d);
            j.kind = JobKind::kTrain;
            j.descriptor = std::move(d);
            j.deps.push_back(train_id);
            for (const std::string& t : test_ids)
              if (t != train_id) j.deps.push_back(t);
            trainers.push_back(std::move(j));
          }
      size_t i = 0;
      for (; i < axis_names.size(); ++i) {
        if (++idx[i] < c.axes.at(axis_names[i]).size()) break;
        idx[i] = 0;
      }
      if (i == axis_names.size()) break;
    }
  }
  std::vector<Job> bounds;
  if (c.bound.present) {
    const Campaign::Bound& b = c.bound;
    std::set<std::string> bound_ids;
    for (const auto& point : world_points(c)) {
      // Settings at this point: the sections, the defaults of the axes this point
      // leaves alone (one at a time), then the point's own values.
      json planner = c.planner, map = c.map, view = c.view;
      json* sections[3] = {&planner, &map, &view};
      const char* names[3] = {"planner", "map", "view"};
      for (const auto& [n, vals] : c.axes)
        for (int i = 0; i < 3; ++i)
          if (setting_section(n) == names[i] && b.one_at_a_time && !c.trains())
            (*sections[i])[n] = setting_default(n);
      auto pick = [&](const char* key, const json& single, const json& fallback) {
        auto it = point.find(key);
        if (it != point.end()) return it->second;
        return single.size() == 1 ? single.front() : fallback;
      };
      for (const auto& [n, v] : point)
        for (int i = 0; i < 3; ++i)
          if (setting_section(n) == names[i]) (*sections[i])[n] = v;
      const json window = pick("window", json(b.window), 5);
      const json include_final = pick("include_final", json(b.include_final), true);
      const json distractors = pick("distractors", json(b.distractors), "any-free");
      const json min_history = pick("min_history", json(b.min_history), 0);
      std::vector<int> sims = c.test_agents;
      if (!c.trains()) sims = {planner.at("simulations").get<int>()};
      const int train_sims = c.trains() ? planner.at("simulations").get<int>() : sims.front();
      json point_json = json::object();
      for (const auto& [n, v] : point) point_json[n] = v;
      for (int set = 0; set < b.map_sets; ++set) {
        std::vector<std::string> ids;
        for (int s : sims)
          ids.push_back(add_plan(
              tests, plan_descriptor(planner, map, view, "test", planner.at("test_maps").get<int>(),
                                     test_map_set_seed(c.root_seed, set), s)));
        json d = {
            {"kind", "bound"},
            {"test_datasets", ids},
            {"train_simulations", train_sims},
            {"window", window},
            {"include_final", include_final},
            {"distractors", distractors},
            {"min_history", min_history},
            {"seeds", b.placement_seeds},
            {"conditions", b.conditions.empty() ? std::vector<std::string>{"all"} : b.conditions},
            {"map_set", set},
            {"point", point_json}};
        Job j;
        j.id = job_id(d);
        j.kind = JobKind::kBound;
        j.descriptor = std::move(d);
        j.deps = ids;
        if (bound_ids.insert(j.id).second) bounds.push_back(std::move(j));
      }
    }
  }
  std::vector<Job> out;
  out.reserve(tests.size() + trains.size() + bounds.size() + trainers.size());
  for (auto* list : {&tests, &trains, &bounds, &trainers})
    for (Job& j : *list) out.push_back(std::move(j));
  return out;
}

BoundJob bound_job(const json& d) {
  try {
    if (!d.is_object() || d.value("kind", "") != "bound")
      throw InputError("not a bound job descriptor");
    BoundJob b;
    b.test_datasets = d.at("test_datasets").get<std::vector<std::string>>();
    if (b.test_datasets.empty()) throw InputError("bound job descriptor: no test_datasets");
    b.train_simulations = d.at("train_simulations").get<uint32_t>();
    b.window = d.at("window").get<int>();
    if (b.window < 1) throw InputError("bound job descriptor: window must be >= 1");
    b.include_final = d.at("include_final").get<bool>();
    b.distractors = d.at("distractors").get<std::string>();
    b.min_history = d.at("min_history").get<int>();
    if (b.min_history < 0) throw InputError("bound job descriptor: min_history must be >= 0");
    b.seeds = d.at("seeds").get<std::vector<uint64_t>>();
    if (b.seeds.empty()) throw InputError("bound job descriptor: no seeds");
    b.conditions = d.at("conditions").get<std::vector<std::string>>();
    b.map_set = d.at("map_set").get<int>();
    b.point = d.at("point");
    if (!b.point.is_object()) throw InputError("bound job descriptor: point is not an object");
    return b;
  } catch (const json::exception& e) {
    throw InputError(std::string("malformed bound job descriptor: ") + e.what());
  }
}

sim::DatasetSettings dataset_settings(const json& d) {
  try {
    if (!d.is_object() || d.value("kind", "") != "plan")
      throw InputError("not a planner job descriptor");
    sim::DatasetSettings s;
    const json& p = d.at("planner");
    s.map = map_settings(p.at("map"));
    s.view = view_settings(p.at("view"));
    s.planner = planner_settings(p);
    s.episode = episode_settings(p);
    s.maps = d.at("maps").get<int>();
    s.trajectories = d.at("trajectories").get<int>();
    s.seed = d.at("seed").get<uint64_t>();
    const std::string split = d.at("split").get<std::string>();
    if (split != "train" && split != "test") throw InputError("unknown split '" + split + "'");
    s.split = split == "train" ? sim::Split::kTrain : sim::Split::kTest;
    const int sims = d.at("simulations").get<int>();
    s.planner.simulations = sims;
    s.simulations = {sims};
    s.own = true;
    return s;
  } catch (const json::exception& e) {
    throw InputError(std::string("malformed planner job descriptor: ") + e.what());
  }
}

json training_config(const json& d) {
  try {
    if (!d.is_object() || d.value("kind", "") != "train")
      throw InputError("not a trainer job descriptor");
    json t = d.at("training");
    t["arch"] = d.at("arch");
    t["lr"] = d.at("lr");
    t["seed"] = d.at("seed");
    for (auto it = d.begin(); it != d.end(); ++it)
      if (setting_section(it.key()) == "training") t[it.key()] = it.value();
    // Campaign names -> the names tom::sps::from_json reads.
    for (const auto& [ours, theirs] :
         {std::pair<const char*, const char*>{"reg_reduction", "reduction"},
          {"val_maps", "validation_maps"}}) {
      if (t.contains(ours)) {
        t[theirs] = t[ours];
        t.erase(ours);
      }
    }
    return t;
  } catch (const json::exception& e) {
    throw InputError(std::string("malformed trainer job descriptor: ") + e.what());
  }
}

std::string job_summary(const json& d) {
  if (!d.is_object()) return "(not a descriptor)";
  const std::string kind = d.value("kind", "?");
  std::string s = kind;
  if (kind == "plan") {
    s += " " + d.value("split", std::string("?")) + " maps=" + d.value("maps", json()).dump() +
         " sims=" + d.value("simulations", json()).dump();
    return s;
  }
  if (kind == "bound") {
    s += " window=" + d.value("window", json()).dump() +
         " include_final=" + d.value("include_final", json()).dump() +
         " map_set=" + d.value("map_set", json()).dump();
    const json point = d.value("point", json::object());
    if (point.is_object())
      for (auto it = point.begin(); it != point.end(); ++it)
        s += " " + it.key() + "=" + short_number(it.value());
    return s;
  }
  static const std::set<std::string> fixed = {
      "kind", "arch", "lr", "seed", "maps", "train_dataset", "test_datasets", "training"};
  for (const char* k : {"maps", "arch", "lr", "seed"})
    if (d.contains(k)) s += std::string(" ") + k + "=" + short_number(d.at(k));
  for (auto it = d.begin(); it != d.end(); ++it)
    if (!fixed.count(it.key())) s += " " + it.key() + "=" + short_number(it.value());
  return s;
}

}  // namespace tom::coord
