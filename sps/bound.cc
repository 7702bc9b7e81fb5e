// The ideal-observer bound as a command of its own (torch-free).
#include "sim/base/error.h"
#include "sps/api.h"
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
  out["train_simulations"] = train_simulations;
  out["conditions"] = nlohmann::json::object();
  for (const Condition& c : conds) {
    const auto& pool = c.kind == Condition::kAgent ? pools.every : pools.base;
    const PlacedSet s = place_all(corpus, pool, c, settings.distractors, settings.window,
                                  condition_seed(seed, c.name), true);
    out["conditions"][c.name] = condition_entry(s, nullptr, ph);
  }
  return out;
}

}  // namespace tom::sps
