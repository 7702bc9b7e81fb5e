// The ideal-observer bound as a command of its own (torch-free).
#include "sim/base/error.h"
#include "sps/api.h"
#include "sps/placement.h"
#include "sps/samples.h"

namespace tom::sps {

nlohmann::json observer_bound(const std::vector<const sim::Dataset*>& test,
                              const std::vector<std::string>& conditions,
                              const std::vector<std::string>& phases, const TrainSettings& settings,
                              uint64_t seed, uint32_t train_simulations) {
  validate(settings);
  const Corpus corpus = make_corpus(test, "bound");
  check_window(corpus, settings.window, "bound");
  check_min_history(corpus, settings.min_history, "bound");
  const std::vector<Condition> conds = parse_conditions(conditions, test);
  const std::vector<Phase> ph = parse_phases(phases);
  if (train_simulations == 0) train_simulations = first_simulations(corpus);
  const SampleOptions opt = sample_options(settings);
  const EvalPools pools = eval_pools(corpus, opt, train_simulations);
  nlohmann::json out;
  out["seed"] = seed;
  out["window"] = settings.window;
  out["include_final"] = settings.include_final;
  out["min_history"] = settings.min_history;
  out["distractors"] = distractor_rule_name(settings.distractors);
  out["input_action"] = input_action_name(settings.input_action);
  out["sample_set"] = sample_set_name(settings.sample_set);
  out["visible"] = visible_rule_name(settings.visible);
  out["rest"] = rest_rule_name(settings.rest);
  out["pad_to"] = corpus.data.front()->settings.episode.pad_to;
  out["train_simulations"] = train_simulations;
  // The base pool's mean trajectory length (steps T, padded ones included).
  double steps = 0;
  size_t trajectories = 0;
  for (const sim::Dataset* d : corpus.data)
    for (const sim::Trajectory& tr : d->trajectories)
      if (pools.base_simulations == 0 || tr.simulations == pools.base_simulations) {
        steps += tr.steps();
        ++trajectories;
      }
  out["trajectories"] = trajectories;
  out["mean_steps"] = trajectories ? steps / static_cast<double>(trajectories) : 0.0;
  out["conditions"] = nlohmann::json::object();
  for (const Condition& c : conds) {
    const auto& pool = c.kind == Condition::kAgent ? pools.every : pools.base;
    const PlacedSet s = place_all(corpus, pool, c, settings, condition_seed(seed, c.name), true);
    out["conditions"][c.name] = condition_entry(s, nullptr, ph);
  }
  return out;
}

}  // namespace tom::sps
