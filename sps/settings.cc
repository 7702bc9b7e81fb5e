// TrainSettings: names, validation and JSON (torch-free).
#include <cmath>
#include <set>
#include <sstream>
#include <string>

#include "sim/error.h"
#include "sps/api.h"

namespace tom::sps {

using sim::InputError;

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

const char* distractor_rule_name(DistractorRule r) {
  return r == DistractorRule::kAvoidVisited ? "avoid-visited" : "any-free";
}

DistractorRule parse_distractor_rule(const std::string& name) {
  if (name == "avoid-visited") return DistractorRule::kAvoidVisited;
  if (name == "any-free") return DistractorRule::kAnyFree;
  throw InputError("unknown distractor rule '" + name + "' (expected avoid-visited or any-free)");
}

void validate(const TrainSettings& s) {
  auto bad = [](const std::string& what) { throw InputError("train settings: " + what); };
  if (!(s.lr > 0) || !std::isfinite(s.lr)) {
    std::ostringstream got;
    got << s.lr;
    bad("lr must be > 0 (got " + got.str() + ")");
  }
  if (s.batch <= 0) bad("batch must be > 0 (got " + std::to_string(s.batch) + ")");
  if (s.max_epochs <= 0) bad("max_epochs must be > 0");
  if (s.patience <= 0) bad("patience must be > 0");
  if (s.min_epochs < 0) bad("min_epochs must be >= 0");
  for (size_t i = 0; i < s.milestones.size(); ++i) {
    if (s.milestones[i] <= 0 || (i > 0 && s.milestones[i] <= s.milestones[i - 1])) {
      bad("milestones must be positive and increasing");
    }
  }
  if (!(s.gamma > 0) || !std::isfinite(s.gamma)) bad("gamma must be > 0");
  if (!(s.l1 >= 0) || !std::isfinite(s.l1)) bad("l1 must be >= 0");
  if (!(s.l2 >= 0) || !std::isfinite(s.l2)) bad("l2 must be >= 0");
  if (s.min_history < 0 || s.min_history > 1000) bad("min_history must be in 0..1000");
  if (s.window < 1 || s.window > kMaxWindow)
    bad("window must be in 1.." + std::to_string(kMaxWindow) + " (got " + std::to_string(s.window) +
        ")");
  if (s.validation_maps < 0) bad("validation_maps must be >= 0");
  if (!(s.validation_fraction > 0 && s.validation_fraction < 1))
    bad("validation_fraction must be in (0, 1)");
  if (s.threads <= 0 || s.threads > 256) bad("threads must be in 1..256");
  if (!(s.dropout >= 0 && s.dropout <= 0.9)) bad("dropout must be in 0..0.9");
}

void to_json(nlohmann::json& j, const TrainSettings& s) {
  j = nlohmann::json{{"arch", arch_name(s.arch)},
                     {"lr", s.lr},
                     {"seed", s.seed},
                     {"batch", s.batch},
                     {"max_epochs", s.max_epochs},
                     {"patience", s.patience},
                     {"min_epochs", s.min_epochs},
                     {"milestones", s.milestones},
                     {"gamma", s.gamma},
                     {"l1", s.l1},
                     {"l2", s.l2},
                     {"reduction", reduction_name(s.reduction)},
                     {"min_history", s.min_history},
                     {"include_final", s.include_final},
                     {"window", s.window},
                     {"symmetry", s.symmetry},
                     {"dropout", s.dropout},
                     {"distractors", distractor_rule_name(s.distractors)},
                     {"validation_maps", s.validation_maps},
                     {"validation_fraction", s.validation_fraction},
                     {"threads", s.threads}};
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
    try {
      if (k == "arch") {
        d.arch = parse_arch(v.get<std::string>());
      } else if (k == "lr") {
        d.lr = v.get<double>();
      } else if (k == "seed") {
        d.seed = v.get<uint64_t>();
      } else if (k == "batch") {
        d.batch = v.get<int>();
      } else if (k == "max_epochs") {
        d.max_epochs = v.get<int>();
      } else if (k == "patience") {
        d.patience = v.get<int>();
      } else if (k == "min_epochs") {
        d.min_epochs = v.get<int>();
      } else if (k == "milestones") {
        d.milestones = v.get<std::vector<int>>();
      } else if (k == "gamma") {
        d.gamma = v.get<double>();
      } else if (k == "l1") {
        d.l1 = v.get<double>();
      } else if (k == "l2") {
        d.l2 = v.get<double>();
      } else if (k == "reduction") {
        d.reduction = parse_reduction(v.get<std::string>());
      } else if (k == "min_history") {
        d.min_history = v.get<int>();
      } else if (k == "include_final") {
        d.include_final = v.get<bool>();
      } else if (k == "window") {
        d.window = v.get<int>();
      } else if (k == "symmetry") {
        d.symmetry = v.get<bool>();
      } else if (k == "dropout") {
        d.dropout = v.get<double>();
      } else if (k == "reg_preset") {
        // applied above
      } else if (k == "distractors") {
        d.distractors = parse_distractor_rule(v.get<std::string>());
      } else if (k == "validation_maps") {
        d.validation_maps = v.get<int>();
      } else if (k == "validation_fraction") {
        d.validation_fraction = v.get<double>();
      } else if (k == "threads") {
        d.threads = v.get<int>();
      } else {
        throw InputError("train settings: unknown key '" + k + "'");
      }
    } catch (const nlohmann::json::exception& e) {
      throw InputError("train settings: bad value for '" + k + "': " + v.dump());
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

}  // namespace tom::sps
