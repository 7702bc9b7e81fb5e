#include "coordinator/campaign/jobs.h"

#include <algorithm>
#include <map>
#include <set>
#include <utility>

#include "sim/base/error.h"
#include "sim/base/rng.h"
#include "sps/api.h"

namespace tom::coord {

using nlohmann::json;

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
// The trainer's default of a setting (SPEC's reading for a reading key).
json sps_fallback(const std::string& name) {
  const SettingSpec* s = tom::find_setting(sps::settings_table(), name);
  return s ? s->fallback : json();
}

bool is_dataset_key(const std::string& k) {
  return k != "simulations" && k != "trajectories" && k != "test_maps";
}

json plan_descriptor(const json& planner, const json& map, const json& view, const char* split,
                     int maps, uint64_t seed, int simulations) {
  PlanJob j;
  for (auto it = planner.begin(); it != planner.end(); ++it)
    if (is_dataset_key(it.key())) j.planner[it.key()] = it.value();
  j.planner["map"] = map;
  j.planner["view"] = view;
  j.split = split;
  j.maps = maps;
  j.seed = seed;
  j.simulations = simulations;
  j.trajectories = planner.at("trajectories").get<int>();
  return to_json(j);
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

namespace {

// Builds the job lists of one campaign (the order of expand_jobs).
class Expansion {
 public:
  Expansion(const Campaign& c, size_t chunk, const std::function<void(std::vector<Job>&)>& sink)
      : c_(c), chunk_(std::max<size_t>(1, chunk)), sink_(sink) {}

  // Two walks of the grid: the first collects the planner and bound jobs
  // (few), which come first; the second makes the trainer jobs and hands
  // them on a chunk at a time, so no more than a chunk of trainer
  // descriptors is held at once.
  void run() {
    walk_grid();
    if (c_.bound.present)
      for (const auto& point : world_points(c_)) add_world_point(point);
    for (auto* list : {&tests_, &trains_, &bounds_})
      for (Job& j : *list) emit(std::move(j));
    trainers_now_ = true;
    walk_grid();
    flush();
  }

 private:
  void walk_grid() {
    std::vector<std::string> names;
    for (const auto& [n, vals] : c_.axes) names.push_back(n);
    for (int maps : c_.maps) {
      std::vector<size_t> idx(names.size(), 0);
      for (;;) {
        add_grid_point(maps, names, idx);
        size_t i = 0;
        for (; i < names.size(); ++i) {
          if (++idx[i] < c_.axes.at(names[i]).size()) break;
          idx[i] = 0;
        }
        if (i == names.size()) break;
      }
    }
  }

  void emit(Job&& j) {
    out_.push_back(std::move(j));
    if (out_.size() >= chunk_) flush();
  }

  void flush() {
    if (out_.empty()) return;
    sink_(out_);
    out_.clear();
  }

  // A planner job, once per id; returns the id.
  std::string add_plan(std::vector<Job>& list, json d) {
    Job j;
    j.id = job_id(d);
    j.kind = JobKind::kPlan;
    j.descriptor = std::move(d);
    if (seen_.insert(j.id).second) list.push_back(j);
    return j.id;
  }

  // The datasets and trainer jobs of one map count at one point of the extra axes.
  void add_grid_point(int maps, const std::vector<std::string>& names,
                      const std::vector<size_t>& idx) {
    json planner = c_.planner, map = c_.map, view = c_.view;
    json extras = json::object();
    for (size_t i = 0; i < names.size(); ++i) {
      const std::string& n = names[i];
      const json& v = c_.axes.at(n)[idx[i]];
      extras[n] = v;
      const std::string s = setting_section(n);
      if (s == "planner") planner[n] = v;
      if (s == "map") map[n] = v;
      if (s == "view") view[n] = v;
    }
    std::vector<std::string> test_ids;
    for (int agents : c_.test_agents)
      test_ids.push_back(add_plan(
          tests_, plan_descriptor(planner, map, view, "test", planner.at("test_maps").get<int>(),
                                  map_set_seed(c_.root_seed, sim::Split::kTest), agents)));
    const std::string train_id =
        add_plan(trains_, plan_descriptor(planner, map, view, "train", maps,
                                          map_set_seed(c_.root_seed, sim::Split::kTrain),
                                          planner.at("simulations").get<int>()));
    if (!trainers_now_) return;
    for (const std::string& arch : c_.archs)
      for (double lr : c_.lr)
        for (uint64_t seed : c_.seeds) {
          TrainJob t;
          t.arch = arch;
          t.lr = lr;
          t.seed = seed;
          t.maps = maps;
          t.train_dataset = train_id;
          t.test_datasets = test_ids;
          t.training = c_.training;
          t.axes = extras;
          Job j;
          j.descriptor = to_json(t);
          j.id = job_id(j.descriptor);
          j.kind = JobKind::kTrain;
          j.deps.push_back(train_id);
          for (const std::string& id : test_ids)
            if (id != train_id) j.deps.push_back(id);
          emit(std::move(j));
        }
  }

  // The bound jobs (one per test map set) of one world point.
  void add_world_point(const std::map<std::string, json>& point) {
    const Campaign::Bound& b = c_.bound;
    // Settings at this point: the sections, the defaults of the axes this point
    // leaves alone (one at a time), then the point's own values.
    json planner = c_.planner, map = c_.map, view = c_.view;
    json* sections[3] = {&planner, &map, &view};
    const char* names[3] = {"planner", "map", "view"};
    for (const auto& [n, vals] : c_.axes)
      for (int i = 0; i < 3; ++i)
        if (setting_section(n) == names[i] && b.one_at_a_time && !c_.trains())
          (*sections[i])[n] = setting_default(n);
    auto pick = [&](const char* key, const json& single, const json& fallback) {
      auto it = point.find(key);
      if (it != point.end()) return it->second;
      return single.size() == 1 ? single.front() : fallback;
    };
    for (const auto& [n, v] : point)
      for (int i = 0; i < 3; ++i)
        if (setting_section(n) == names[i]) (*sections[i])[n] = v;
    BoundJob bj;
    bj.window = pick("window", json(b.window), 5).get<int>();
    bj.include_final = pick("include_final", json(b.include_final), true).get<bool>();
    bj.distractors = pick("distractors", json(b.distractors), "any-free").get<std::string>();
    bj.min_history = pick("min_history", json(b.min_history), 0).get<int>();
    for (const std::string& r : sps::reading_keys()) {
      const auto given = b.readings.find(r);
      const json none = json::array();
      const json v =
          pick(r.c_str(), given == b.readings.end() ? none : json(given->second), json());
      // SPEC's reading is left out, so the job is the one it was before.
      if (!v.is_null() && v != sps_fallback(r)) bj.readings[r] = v;
    }
    std::vector<int> sims = c_.test_agents;
    if (!c_.trains()) sims = {planner.at("simulations").get<int>()};
    bj.train_simulations =
        static_cast<uint32_t>(c_.trains() ? planner.at("simulations").get<int>() : sims.front());
    bj.seeds = b.placement_seeds;
    bj.conditions = b.conditions.empty() ? std::vector<std::string>{"all"} : b.conditions;
    for (const auto& [n, v] : point) bj.point[n] = v;
    for (int set = 0; set < b.map_sets; ++set) {
      bj.test_datasets.clear();
      for (int s : sims)
        bj.test_datasets.push_back(add_plan(
            tests_, plan_descriptor(planner, map, view, "test", planner.at("test_maps").get<int>(),
                                    test_map_set_seed(c_.root_seed, set), s)));
      bj.map_set = set;
      Job j;
      j.descriptor = to_json(bj);
      j.id = job_id(j.descriptor);
      j.kind = JobKind::kBound;
      j.deps = bj.test_datasets;
      if (bound_ids_.insert(j.id).second) bounds_.push_back(std::move(j));
    }
  }

  const Campaign& c_;
  const size_t chunk_;
  const std::function<void(std::vector<Job>&)>& sink_;
  bool trainers_now_ = false;  // the second walk
  std::vector<Job> tests_, trains_, bounds_, out_;
  std::set<std::string> seen_, bound_ids_;
};

}  // namespace

std::vector<Job> expand_jobs(const Campaign& c, uint64_t max_jobs) {
  std::vector<Job> all;
  expand_jobs_in_chunks(c, max_jobs, 4096, [&](std::vector<Job>& chunk) {
    for (Job& j : chunk) all.push_back(std::move(j));
  });
  return all;
}

void expand_jobs_in_chunks(const Campaign& c, uint64_t max_jobs, size_t chunk,
                           const std::function<void(std::vector<Job>&)>& sink) {
  check_job_count(c, max_jobs);
  Expansion(c, chunk, sink).run();
}

sim::DatasetSettings dataset_settings(const PlanJob& job) {
  try {
    sim::DatasetSettings s;
    const json& p = job.planner;
    s.map = map_settings(p.at("map"));
    s.view = view_settings(p.at("view"));
    s.planner = planner_settings(p);
    s.episode = episode_settings(p);
    s.maps = job.maps;
    s.trajectories = job.trajectories;
    s.seed = job.seed;
    s.split = job.split == "train" ? sim::Split::kTrain : sim::Split::kTest;
    s.planner.simulations = job.simulations;
    s.simulations = {job.simulations};
    s.own = true;
    return s;
  } catch (const json::exception& e) {
    throw InputError(std::string("malformed planner job descriptor: ") + e.what());
  }
}

sim::DatasetSettings dataset_settings(const json& d) {
  return dataset_settings(plan_job(d));
}

json training_config(const TrainJob& job) {
  json t = job.training;
  t["arch"] = job.arch;
  t["lr"] = job.lr;
  t["seed"] = job.seed;
  for (auto it = job.axes.begin(); it != job.axes.end(); ++it)
    if (setting_section(it.key()) == "training") t[it.key()] = it.value();
  return t;
}

json training_config(const json& d) {
  return training_config(train_job(d));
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
