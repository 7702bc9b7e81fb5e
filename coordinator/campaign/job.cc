#include "coordinator/campaign/job.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

#include "sim/base/error.h"
#include "sps/api.h"

namespace tom::coord {

using nlohmann::json;

const char* kind_name(JobKind k) {
  switch (k) {
    case JobKind::kPlan:
      return "plan";
    case JobKind::kTrain:
      return "train";
    case JobKind::kBound:
      return "bound";
  }
  return "?";
}

JobKind parse_kind(const std::string& name) {
  for (JobKind k : {JobKind::kPlan, JobKind::kTrain, JobKind::kBound})
    if (name == kind_name(k)) return k;
  throw InputError("unknown job kind '" + name + "' (valid: plan, train, bound)");
}

const char* state_name(JobState s) {
  switch (s) {
    case JobState::kPending:
      return "pending";
    case JobState::kAssigned:
      return "assigned";
    case JobState::kRunning:
      return "running";
    case JobState::kDone:
      return "done";
    case JobState::kFailed:
      return "failed";
  }
  return "?";
}

JobState parse_state(const std::string& n) {
  for (JobState s : {JobState::kPending, JobState::kAssigned, JobState::kRunning, JobState::kDone,
                     JobState::kFailed})
    if (n == state_name(s)) return s;
  throw InputError("unknown job state '" + n +
                   "' (valid: pending, assigned, running, done, failed)");
}

namespace {

// A bound as text: whole numbers without a fraction ("> 0", not "> 0.0").
std::string bound_text(double b) {
  return b == std::floor(b) && std::abs(b) < 1e15 ? std::to_string(static_cast<int64_t>(b))
                                                  : json(b).dump();
}

// Reads the fields of one JSON object, naming "<where>.<key>" in every error.
class Fields {
 public:
  Fields(const json& j, std::string where) : j_(j), where_(std::move(where)) {
    if (!j_.is_object()) throw InputError(where_ + ": not an object");
    if (auto v = j_.find("version"); v != j_.end()) {
      if (!v->is_number_integer() || v->get<int64_t>() <= 0)
        fail("version", "expected a positive integer");
      if (v->get<int64_t>() > kJobContractVersion)
        fail("version", "version " + v->dump() + " is newer than this build reads (" +
                            std::to_string(kJobContractVersion) + ")");
    }
    used_.insert("version");
  }

  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw InputError(where_ + "." + key + ": " + what);
  }

  const json& at(const char* key) {
    used_.insert(key);
    auto it = j_.find(key);
    if (it == j_.end()) fail(key, "missing");
    return *it;
  }
  bool has(const char* key) const { return j_.contains(key); }

  void kind(const char* want) {
    const json& k = at("kind");
    if (!k.is_string() || k.get<std::string>() != want)
      fail("kind", std::string("expected \"") + want + "\", got " + k.dump());
  }
  std::string string(const char* key) {
    const json& v = at(key);
    if (!v.is_string()) fail(key, "expected a string");
    return v.get<std::string>();
  }
  std::string choice(const char* key, const std::set<std::string>& valid) {
    const std::string s = string(key);
    if (!valid.count(s)) {
      std::string list;
      size_t i = 0;
      for (const auto& v : valid) {
        if (i > 0) list += i + 1 == valid.size() ? " or " : ", ";
        list += "\"" + v + "\"";
        ++i;
      }
      fail(key, "expected " + list + ", got \"" + s + "\"");
    }
    return s;
  }
  bool boolean(const char* key) {
    const json& v = at(key);
    if (!v.is_boolean()) fail(key, "expected true or false");
    return v.get<bool>();
  }
  double number(const char* key, double lo, bool lo_open) {
    const json& v = at(key);
    if (!v.is_number()) fail(key, "expected a number");
    const double d = v.get<double>();
    if (!std::isfinite(d) || (lo_open ? !(d > lo) : !(d >= lo)))
      fail(key, std::string("must be ") + (lo_open ? "> " : ">= ") + bound_text(lo) + ", got " +
                    v.dump());
    return d;
  }
  // An integer in [lo, hi].
  int64_t integer(const char* key, int64_t lo, int64_t hi) {
    const json& v = at(key);
    if (!v.is_number_integer()) fail(key, "expected an integer");
    const bool out = v.is_number_unsigned()
                         ? v.get<uint64_t>() > static_cast<uint64_t>(hi) ||
                               (lo > 0 && v.get<uint64_t>() < static_cast<uint64_t>(lo))
                         : v.get<int64_t>() < lo || v.get<int64_t>() > hi;
    if (out)
      fail(key,
           "must be in " + std::to_string(lo) + ".." + std::to_string(hi) + ", got " + v.dump());
    return v.get<int64_t>();
  }
  uint64_t unsigned64(const json& v, const std::string& key) const {
    if (!v.is_number_unsigned() && !(v.is_number_integer() && v.get<int64_t>() >= 0))
      fail(key, "expected a non-negative integer");
    return v.get<uint64_t>();
  }
  uint64_t unsigned64(const char* key) { return unsigned64(at(key), key); }
  std::vector<std::string> strings(const char* key, bool non_empty) {
    const json& v = at(key);
    if (!v.is_array()) fail(key, "expected an array of strings");
    std::vector<std::string> out;
    for (size_t i = 0; i < v.size(); ++i) {
      if (!v[i].is_string()) fail(key + ("[" + std::to_string(i) + "]"), "expected a string");
      out.push_back(v[i].get<std::string>());
    }
    if (non_empty && out.empty()) fail(key, "empty");
    return out;
  }
  json object(const char* key) {
    const json& v = at(key);
    if (!v.is_object()) fail(key, "expected an object");
    return v;
  }
  // Keys of the object not read so far, in order.
  std::vector<std::string> unread() const {
    std::vector<std::string> out;
    for (auto it = j_.begin(); it != j_.end(); ++it)
      if (!used_.count(it.key())) out.push_back(it.key());
    return out;
  }
  void no_other_keys() const {
    const auto rest = unread();
    if (!rest.empty()) fail(rest.front(), "unknown key");
  }
  const json& value(const std::string& key) const { return j_.at(key); }

 private:
  const json& j_;
  std::string where_;
  std::set<std::string> used_;
};

constexpr int64_t kMaxCount = 1000000000;

}  // namespace

json to_json(const PlanJob& j) {
  return {{"kind", "plan"},
          {"split", j.split},
          {"maps", j.maps},
          {"seed", j.seed},
          {"simulations", j.simulations},
          {"trajectories", j.trajectories},
          {"planner", j.planner}};
}

PlanJob plan_job(const json& j, const std::string& where) {
  Fields f(j, where);
  f.kind("plan");
  PlanJob p;
  p.split = f.choice("split", {"train", "test"});
  p.maps = static_cast<int>(f.integer("maps", 1, kMaxCount));
  p.seed = f.unsigned64("seed");
  p.simulations = static_cast<int>(f.integer("simulations", 1, kMaxCount));
  p.trajectories = static_cast<int>(f.integer("trajectories", 1, kMaxCount));
  p.planner = f.object("planner");
  f.no_other_keys();
  return p;
}

json to_json(const TrainJob& j) {
  json d = {{"kind", "train"},
            {"arch", j.arch},
            {"lr", j.lr},
            {"seed", j.seed},
            {"maps", j.maps},
            {"train_dataset", j.train_dataset},
            {"test_datasets", j.test_datasets},
            {"training", j.training}};
  for (auto it = j.axes.begin(); it != j.axes.end(); ++it) d[it.key()] = it.value();
  return d;
}

TrainJob train_job(const json& j, const std::string& where) {
  Fields f(j, where);
  f.kind("train");
  TrainJob t;
  t.arch = f.choice("arch", {"bel", "nobel"});
  t.lr = f.number("lr", 0, true);
  t.seed = f.unsigned64("seed");
  t.maps = static_cast<int>(f.integer("maps", 1, kMaxCount));
  t.train_dataset = f.string("train_dataset");
  t.test_datasets = f.strings("test_datasets", false);
  t.training = f.object("training");
  for (const std::string& k : f.unread()) t.axes[k] = f.value(k);
  return t;
}

json to_json(const BoundJob& b) {
  json j = {{"kind", "bound"},
            {"test_datasets", b.test_datasets},
            {"train_simulations", b.train_simulations},
            {"window", b.window},
            {"include_final", b.include_final},
            {"distractors", b.distractors},
            {"min_history", b.min_history},
            {"seeds", b.seeds},
            {"conditions", b.conditions},
            {"map_set", b.map_set},
            {"point", b.point}};
  // Left out at SPEC's readings: the ids of bound jobs made before stay.
  if (!b.readings.empty()) j["readings"] = b.readings;
  return j;
}

BoundJob bound_job(const json& j, const std::string& where) {
  Fields f(j, where);
  f.kind("bound");
  BoundJob b;
  b.test_datasets = f.strings("test_datasets", true);
  b.train_simulations = static_cast<uint32_t>(f.integer("train_simulations", 0, UINT32_MAX));
  b.window = static_cast<int>(f.integer("window", 1, kMaxCount));
  b.include_final = f.boolean("include_final");
  b.distractors = f.choice("distractors", {"any-free", "avoid-visited", "seen-empty"});
  b.min_history = static_cast<int>(f.integer("min_history", 0, kMaxCount));
  const json& seeds = f.at("seeds");
  if (!seeds.is_array() || seeds.empty()) f.fail("seeds", "expected a non-empty array");
  for (size_t i = 0; i < seeds.size(); ++i)
    b.seeds.push_back(f.unsigned64(seeds[i], "seeds[" + std::to_string(i) + "]"));
  b.conditions = f.strings("conditions", true);
  b.map_set = static_cast<int>(f.integer("map_set", 0, kMaxCount));
  b.point = f.object("point");
  if (j.contains("readings")) {
    b.readings = f.object("readings");
    for (auto it = b.readings.begin(); it != b.readings.end(); ++it) {
      const auto& keys = sps::reading_keys();
      const SettingSpec* spec = tom::find_setting(sps::settings_table(), it.key());
      if (std::find(keys.begin(), keys.end(), it.key()) == keys.end() || !spec)
        f.fail("readings", "unknown reading '" + it.key() + "'");
      if (const auto why = check_setting(*spec, it.value()))
        f.fail("readings", it.key() + " " + *why);
    }
  }
  f.no_other_keys();
  return b;
}

json to_json(const PlanResult& r) {
  return {{"dataset_id", r.dataset_id}, {"content_hash", r.content_hash},
          {"bytes", r.bytes},           {"trajectories", r.trajectories},
          {"samples", r.samples},       {"mean_steps", r.mean_steps},
          {"reach_rate", r.reach_rate}};
}

PlanResult plan_result(const json& j, const std::string& where) {
  Fields f(j, where);
  PlanResult r;
  r.dataset_id = f.string("dataset_id");
  r.content_hash = f.string("content_hash");
  r.bytes = f.unsigned64("bytes");
  r.trajectories = static_cast<int>(f.integer("trajectories", 0, kMaxCount));
  r.samples = f.integer("samples", 0, std::numeric_limits<int64_t>::max());
  r.mean_steps = f.number("mean_steps", 0, false);
  r.reach_rate = f.number("reach_rate", 0, false);
  if (r.reach_rate > 1) f.fail("reach_rate", "must be <= 1, got " + json(r.reach_rate).dump());
  f.no_other_keys();
  return r;
}

json to_json(const TrainResult& r) {
  return {{"train", r.run}, {"metrics", r.metrics}};
}

TrainResult train_result(const json& j, const std::string& where) {
  Fields f(j, where);
  TrainResult r;
  r.run = f.object("train");
  r.metrics = f.object("metrics");
  f.no_other_keys();
  return r;
}

}  // namespace tom::coord
