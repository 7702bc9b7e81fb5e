// TrainSettings: names, validation and JSON (torch-free).
#include <cmath>
#include <limits>
#include <set>
#include <sstream>
#include <string>

#include "sim/base/error.h"
#include "sps/api.h"
#include "sps/placement.h"

namespace tom::sps {

const char* arch_name(Arch a) {
  return a == Arch::kBel ? "bel" : "nobel";
}

Arch parse_arch(const std::string& name) {
  if (name == "bel") return Arch::kBel;
  if (name == "nobel") return Arch::kNobel;
  throw InputError("unknown arch '" + name + "' (expected bel or nobel)");
}

const char* reduction_name(RegReduction r) {
  switch (r) {
    case RegReduction::kSum:
      return "sum";
    case RegReduction::kMean:
      return "mean";
    case RegReduction::kLayerMean:
      return "layer-mean";
  }
  return "?";
}

RegReduction parse_reduction(const std::string& name) {
  if (name == "sum") return RegReduction::kSum;
  if (name == "mean") return RegReduction::kMean;
  if (name == "layer-mean") return RegReduction::kLayerMean;
  throw InputError("unknown regularisation reduction '" + name +
                   "' (expected sum, mean or layer-mean)");
}

namespace {

// The names of an enum's values, in value order: one list serves the name,
// the parser and the settings table's choices.
const std::vector<std::string> kDistractorNames = {"avoid-visited", "any-free", "seen-empty"};
const std::vector<std::string> kInputActionNames = {"previous", "current"};
const std::vector<std::string> kSampleSetNames = {"every", "full-window", "one-per-trajectory"};
const std::vector<std::string> kVisibleNames = {"seen-by-t", "in-view"};
const std::vector<std::string> kRestNames = {"random", "absent", "seen-empty"};

template <class E>
const char* enum_name(const std::vector<std::string>& names, E e) {
  const size_t i = static_cast<size_t>(e);
  return i < names.size() ? names[i].c_str() : "?";
}

template <class E>
E parse_enum(const std::vector<std::string>& names, const std::string& name, const char* what) {
  std::string list;
  for (size_t i = 0; i < names.size(); ++i) {
    if (names[i] == name) return static_cast<E>(i);
    list += (i == 0 ? "" : i + 1 == names.size() ? " or " : ", ") + names[i];
  }
  throw InputError(std::string("unknown ") + what + " '" + name + "' (expected " + list + ")");
}

}  // namespace

const char* distractor_rule_name(DistractorRule r) {
  return enum_name(kDistractorNames, r);
}

DistractorRule parse_distractor_rule(const std::string& name) {
  return parse_enum<DistractorRule>(kDistractorNames, name, "distractor rule");
}

const char* input_action_name(InputAction a) {
  return enum_name(kInputActionNames, a);
}

const char* sample_set_name(SampleSet s) {
  return enum_name(kSampleSetNames, s);
}

const char* visible_rule_name(VisibleRule v) {
  return enum_name(kVisibleNames, v);
}

const char* rest_rule_name(RestRule r) {
  return enum_name(kRestNames, r);
}

const std::vector<std::string>& reading_keys() {
  static const std::vector<std::string> k = {"input_action", "sample_set", "visible", "rest"};
  return k;
}

nlohmann::json reading_values(const TrainSettings& s, int pad_to) {
  nlohmann::json j = nlohmann::json::object();
  if (pad_to != 0) j["pad_to"] = pad_to;
  nlohmann::json all = s;  // to_json leaves readings at SPEC's value out
  for (const std::string& k : reading_keys())
    if (all.contains(k)) j[k] = all[k];
  return j;
}

namespace {

using nlohmann::json;
constexpr double kInf = std::numeric_limits<double>::infinity();

// One key of TrainSettings: its entry of the table and its accessors.
struct Key {
  SettingSpec spec;
  json (*get)(const TrainSettings&);         // nullptr: not a field (reg_preset)
  void (*set)(TrainSettings&, const json&);  // throws InputError on a bad name
};

#define TOM_FIELD(member)                                \
  [](const TrainSettings& t) { return json(t.member); }, \
      [](TrainSettings& t, const json& v) { v.get_to(t.member); }

// The network and optimiser keys, then (sample_keys) the data and run keys.
std::vector<Key> optimiser_keys() {
  using T = SettingType;
  return {
      {setting("training", "arch", T::kString, "network heads: bel adds the belief head to nobel")
           .one_of({"bel", "nobel"})
           .outside_campaigns(),
       [](const TrainSettings& t) { return json(arch_name(t.arch)); },
       [](TrainSettings& t, const json& v) { t.arch = parse_arch(v.get<std::string>()); }},
      {setting("training", "lr", T::kFloat, "Adam learning rate")
           .range(0, kInf, true)
           .outside_campaigns(),
       TOM_FIELD(lr)},
      {setting("training", "seed", T::kInt,
               "weights, shuffling, distractor draws, validation split")
           .range(0, kInf)
           .outside_campaigns(),
       TOM_FIELD(seed)},
      {setting("training", "batch", T::kInt, "batch size").range(1, 1e6), TOM_FIELD(batch)},
      {setting("training", "max_epochs", T::kInt, "epoch cap").range(1, 1e6),
       TOM_FIELD(max_epochs)},
      {setting("training", "patience", T::kInt,
               "epochs without a better validation accuracy before stopping")
           .range(1, 1e6),
       TOM_FIELD(patience)},
      {setting("training", "min_epochs", T::kInt,
               "never stop early before this epoch (at most max_epochs)")
           .range(0, 1e6),
       TOM_FIELD(min_epochs)},
      {setting("training", "milestones", T::kIntList,
               "epochs after which the learning rate is multiplied by gamma")
           .range(1, 1e6),
       TOM_FIELD(milestones)},
      {setting("training", "gamma", T::kFloat, "learning-rate factor at each milestone")
           .range(0, 1, true),
       TOM_FIELD(gamma)},
      {setting("training", "l1", T::kFloat, "L1 coefficient").range(0, kInf), TOM_FIELD(l1)},
      {setting("training", "l2", T::kFloat, "L2 coefficient").range(0, kInf), TOM_FIELD(l2)},
      {setting("training", "reduction", T::kString, "how L1/L2 are normalised over the weights")
           .one_of({"sum", "mean", "layer-mean"})
           .formerly("reg_reduction"),
       [](const TrainSettings& t) { return json(reduction_name(t.reduction)); },
       [](TrainSettings& t, const json& v) {
         t.reduction = parse_reduction(v.get<std::string>());
       }},
      {setting("training", "reg_preset", T::kString,
               "named l1, l2 and reduction (not combined with them): paper 5e-3/1e-3, light "
               "5e-4/1e-4, both summed")
           .one_of({"paper", "light"}),
       nullptr, nullptr},
      {setting("training", "dropout", T::kFloat,
               "dropout before the map heads' linear layers, in training only (0: none)")
           .range(0, 0.9),
       TOM_FIELD(dropout)},
      {setting("training", "reg_action_head", T::kBool,
               "the L1/L2 penalty also covers the action head's weights (the paper's summed "
               "penalty drives them to zero)"),
       TOM_FIELD(reg_action_head)},
  };
}

std::vector<Key> sample_keys() {
  using T = SettingType;
  return {
      {setting("training", "min_history", T::kInt, "keep samples with t >= min_history")
           .range(0, 1000),
       TOM_FIELD(min_history)},
      {setting("training", "include_final", T::kBool,
               "also the step t = T, the actor on the target"),
       TOM_FIELD(include_final)},
      {setting("training", "window", T::kInt, "past steps in the input (at most planner.step_cap)")
           .range(1, kMaxWindow),
       TOM_FIELD(window)},
      {setting("training", "symmetry", T::kBool,
               "draw one of the map's 8 symmetries per sample and epoch"),
       TOM_FIELD(symmetry)},
      {setting("training", "distractor_draws", T::kInt,
               "times each training sample is seen per epoch, each with its own distractors and "
               "symmetry")
           .range(1, 64),
       TOM_FIELD(distractor_draws)},
      {setting("training", "distractors", T::kString, "where distractors may be placed")
           .one_of(kDistractorNames),
       [](const TrainSettings& t) { return json(distractor_rule_name(t.distractors)); },
       [](TrainSettings& t, const json& v) {
         t.distractors = parse_distractor_rule(v.get<std::string>());
       }},
      {setting("training", "input_action", T::kString,
               "reading: the input's action planes hold a_{t-1} (previous) or a_t (current; "
               "labels a_{t+1}, p_{t+2})")
           .one_of(kInputActionNames)
           .omitted_at_default(),
       [](const TrainSettings& t) { return json(input_action_name(t.input_action)); },
       [](TrainSettings& t, const json& v) {
         t.input_action =
             parse_enum<InputAction>(kInputActionNames, v.get<std::string>(), "input_action");
       }},
      {setting("training", "sample_set", T::kString,
               "reading: every step a sample, only steps with a full window, or one step per "
               "trajectory")
           .one_of(kSampleSetNames)
           .omitted_at_default(),
       [](const TrainSettings& t) { return json(sample_set_name(t.sample_set)); },
       [](TrainSettings& t, const json& v) {
         t.sample_set = parse_enum<SampleSet>(kSampleSetNames, v.get<std::string>(), "sample_set");
       }},
      {setting("training", "visible", T::kString,
               "reading: a condition's 'target visible' split is seen by t or in view at t")
           .one_of(kVisibleNames)
           .omitted_at_default(),
       [](const TrainSettings& t) { return json(visible_rule_name(t.visible)); },
       [](TrainSettings& t, const json& v) {
         t.visible = parse_enum<VisibleRule>(kVisibleNames, v.get<std::string>(), "visible");
       }},
      {setting("training", "rest", T::kString,
               "reading: the 3-k other distractors of neglected, viewed and aligned: by the "
               "condition's rule (random), absent, or on cells seen by t (seen-empty)")
           .one_of(kRestNames)
           .omitted_at_default(),
       [](const TrainSettings& t) { return json(rest_rule_name(t.rest)); },
       [](TrainSettings& t, const json& v) {
         t.rest = parse_enum<RestRule>(kRestNames, v.get<std::string>(), "rest");
       }},
      {setting("training", "validation_maps", T::kInt,
               "validation maps taken from the training maps, fewer than the smallest grid.maps "
               "(0: validation_fraction of them)")
           .range(0, 1e6)
           .formerly("val_maps"),
       TOM_FIELD(validation_maps)},
      {setting("training", "validation_fraction", T::kFloat,
               "share of the training maps held out when validation_maps is 0")
           .range(0, 1, true, true)
           .outside_campaigns(),
       TOM_FIELD(validation_fraction)},
      {setting("training", "threads", T::kInt, "LibTorch intra-op threads (a worker uses 1)")
           .range(1, 256)
           .outside_campaigns(),
       TOM_FIELD(threads)},
  };
}

const std::vector<Key>& keys() {
  static const std::vector<Key> k = [] {
    std::vector<Key> all = optimiser_keys();
    for (Key& key : sample_keys()) all.push_back(std::move(key));
    return all;
  }();
  return k;
}

#undef TOM_FIELD

const Key* find_key(const std::string& name) {
  return find_named(keys(), name);
}

}  // namespace

const std::vector<SettingSpec>& settings_table() {
  static const std::vector<SettingSpec> t = specs_with_defaults(keys(), TrainSettings{});
  return t;
}

void validate(const TrainSettings& s) {
  for (const Key& k : keys()) {
    if (!k.get) continue;
    if (const auto why = check_setting(k.spec, k.get(s)))
      throw InputError("train settings: " + std::string(k.spec.name) + " " + *why);
  }
}

void to_json(nlohmann::json& j, const TrainSettings& s) {
  j = json::object();
  static const TrainSettings defaults;
  for (const Key& k : keys()) {
    if (!k.get) continue;
    json v = k.get(s);
    // Readings at SPEC's value are left out: run files keep their bytes.
    if (k.spec.omit_default && v == k.get(defaults)) continue;
    j[k.spec.name] = std::move(v);
  }
}

nlohmann::json normalized_settings(const nlohmann::json& stored) {
  TrainSettings t;
  from_json(stored, t);
  return nlohmann::json(t);
}

void from_json(const nlohmann::json& j, TrainSettings& s) {
  if (!j.is_object()) throw InputError("train settings: expected a JSON object");
  TrainSettings d;
  if (j.contains("reg_preset")) {
    for (const char* k : {"l1", "l2", "reduction"}) {
      if (j.contains(k))
        throw InputError(std::string("train settings: key 'reg_preset' cannot be combined with '") +
                         k + "'");
    }
    const nlohmann::json& v = j.at("reg_preset");
    if (!v.is_string()) throw InputError("train settings: bad value for 'reg_preset': " + v.dump());
    apply_reg_preset(v.get<std::string>(), &d);
  }
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string& k = it.key();
    const nlohmann::json& v = it.value();
    const Key* key = find_key(k);
    if (!key) {
      if (const SettingSpec* now = renamed_setting(settings_table(), k))
        throw InputError("train settings: key '" + k + "' is now spelled '" + now->name + "'");
      throw InputError("train settings: unknown key '" + k + "'");
    }
    if (!key->set) continue;  // reg_preset: applied above
    if (!setting_type_ok(key->spec, v))
      throw InputError("train settings: bad value for '" + k + "': " + v.dump());
    try {
      key->set(d, v);
    } catch (const InputError& e) {
      const std::string msg = e.what();
      if (msg.find("'" + k + "'") != std::string::npos) throw;
      throw InputError("train settings: key '" + k + "': " + msg);
    }
  }
  s = d;
}

void apply_reg_preset(const std::string& name, TrainSettings* s) {
  if (name == "paper") {
    s->l1 = 0.005;
    s->l2 = 0.001;
    s->reduction = RegReduction::kSum;
  } else if (name == "light") {
    s->l1 = 0.0005;
    s->l2 = 0.0001;
    s->reduction = RegReduction::kSum;
  } else {
    throw InputError("unknown regularisation preset '" + name + "' (expected paper or light)");
  }
}

std::string model_path_for(const std::string& run_json) {
  const std::string ext = ".json";
  if (run_json.size() > ext.size() &&
      run_json.compare(run_json.size() - ext.size(), ext.size(), ext) == 0) {
    return run_json.substr(0, run_json.size() - ext.size()) + ".pt";
  }
  return run_json + ".pt";
}

// Condition names live here, not in placement.cc, so that campaign files are
// checked by the same parser without linking LibTorch (tom_sps_settings).
namespace {
int parse_k(const std::string& name, size_t at) {
  if (at >= name.size() || name[at] < '1' || name[at] > '3') return 0;
  return name[at] - '0';
}
}  // namespace

Condition parse_condition(const std::string& name) {
  Condition c;
  c.name = name;
  auto split_kind = [&](const std::string& prefix, Condition::Kind kind) {
    if (name.rfind(prefix, 0) != 0) return false;
    const int k = parse_k(name, prefix.size());
    const std::string rest = k ? name.substr(prefix.size() + 1) : std::string();
    if (k == 0 || (rest != "-seen" && rest != "-unseen")) {
      throw InputError("unknown condition '" + name + "' (expected " + prefix + "K-seen or " +
                       prefix + "K-unseen with K = 1..3)");
    }
    c.kind = kind;
    c.k = k;
    c.seen = rest == "-seen";
    return true;
  };
  if (name == "global") {
    c.kind = Condition::kGlobal;
  } else if (name == "hidden") {
    c.kind = Condition::kHidden;
  } else if (name == "hidden-history") {
    c.kind = Condition::kHiddenHistory;
  } else if (split_kind("neglected-", Condition::kNeglected) ||
             split_kind("viewed-", Condition::kViewed) ||
             split_kind("aligned-", Condition::kAligned)) {
  } else if (name.rfind("agent-", 0) == 0 && name.size() > 6 && name.size() < 16 &&
             name.find_first_not_of("0123456789", 6) == std::string::npos &&
             (name[6] != '0' || name.size() == 7)) {  // no leading zero: one name per S
    c.kind = Condition::kAgent;
    c.simulations = static_cast<uint32_t>(std::stoul(name.substr(6)));
    if (c.simulations == 0)
      throw InputError("unknown condition '" + name + "' (agent-S needs S > 0)");
  } else {
    throw InputError(
        "unknown condition '" + name +
        "' (known: global, hidden, hidden-history, neglected-K-seen, neglected-K-unseen, "
        "viewed-K-seen, viewed-K-unseen, aligned-K-seen, aligned-K-unseen for K = 1..3, "
        "agent-S, all)");
  }
  return c;
}

}  // namespace tom::sps
