// tomsweep train / eval: the Social Perception System's commands (sps/api.h).
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <set>
#include <string>

#include <nlohmann/json.hpp>

#include "sim/base/error.h"
#include "sim/base/files.h"
#include "sim/dataset.h"
#include "sps/api.h"
#include "workers/cli/cli.h"
#include "workers/cli/cli_settings.h"
#include "workers/cli/progress.h"

namespace tom::workers {

namespace {

// Each command's keys of sps::settings_table() are in `settings`.
struct TrainCli {
  std::vector<std::string> data;
  SettingOptions settings;
  std::string checkpoint;
  std::string out;
};

struct EvalCli {
  std::string model;
  std::vector<std::string> data;
  std::vector<std::string> conditions{"all"};
  std::vector<std::string> phases{"all"};
  SettingOptions settings;
  std::string out;
  bool unchecked = false;
};

struct BoundCli {
  std::vector<std::string> data;
  std::vector<std::string> conditions{"all"};
  std::vector<std::string> phases{"all"};
  SettingOptions settings;
  uint32_t simulations = 0;
  std::string out;
};

// The training settings `o` gives over the defaults (reg_preset applied as
// campaigns apply it); InputError naming the first bad one.
sps::TrainSettings train_settings(const SettingOptions& o) {
  sps::TrainSettings s;
  const nlohmann::json given = o.given();
  sps::from_json(given, s);
  sps::validate(s);
  // A --min-epochs given above the cap would be ignored; the default one
  // gives way to a lower --max-epochs by design ("at most max_epochs").
  if (given.contains("min_epochs") && s.min_epochs > s.max_epochs)
    throw InputError("--min-epochs " + std::to_string(s.min_epochs) + ": must be <= max_epochs (" +
                     std::to_string(s.max_epochs) +
                     (given.contains("max_epochs") ? ")" : ", its default)"));
  return s;
}

// Writes `j` to `path` (tom::write_file_atomically).
void write_json(const nlohmann::json& j, const std::string& path) {
  write_file_atomically(path, j.dump(2) + "\n");
}

std::vector<sim::Dataset> read_all(const std::vector<std::string>& paths) {
  // The same file twice would count every sample twice.
  std::set<std::string> seen;
  for (const std::string& p : paths) {
    std::error_code ec;
    const std::string key = std::filesystem::weakly_canonical(p, ec).string();
    if (!seen.insert(ec ? p : key).second)
      throw InputError("--data '" + p + "' is given twice; its samples would count twice");
  }
  std::vector<sim::Dataset> out;
  out.reserve(paths.size());
  for (const std::string& p : paths) out.push_back(sim::read_dataset(p));
  return out;
}

std::string file_hash(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                   std::istreambuf_iterator<char>());
  return sim::hex64(sim::fnv1a64(bytes.data(), bytes.size()));
}

// The model a run JSON (or the .pt itself) names, verified against the
// "model_hash" the run JSON beside it records; InputError if they differ.
void verify_model(const std::string& model_arg) {
  std::error_code ec;
  const auto st = std::filesystem::status(model_arg, ec);
  if (std::filesystem::exists(st) && !std::filesystem::is_directory(st) &&
      !std::filesystem::is_regular_file(st))
    throw InputError("--model '" + model_arg + "' is not a regular file");
  const std::string ext = ".json";
  std::string run_json = model_arg;
  if (run_json.size() <= ext.size() ||
      run_json.compare(run_json.size() - ext.size(), ext.size(), ext) != 0) {
    const std::string pt = ".pt";
    if (run_json.size() <= pt.size()) return;
    run_json = run_json.substr(0, run_json.size() - pt.size()) + ext;
  }
  std::ifstream in(run_json);
  if (!in) return;  // a bare model file: nothing recorded to check against
  nlohmann::json run;
  try {
    run = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception&) {
    return;  // resolve_model_path reports a bad run file
  }
  if (run.is_object() && run.contains("diverged"))
    throw InputError(run_json + ": this training run diverged (" + run["diverged"].dump() +
                     ") and has no model to evaluate");
  if (!run.is_object() || !run.contains("model_hash") || !run["model_hash"].is_string()) return;
  const std::string model = sps::model_path_for(run_json);
  // A missing model or a folder has no hash to compare: say what it is.
  if (!std::filesystem::exists(model))
    throw InputError("model file '" + model + "' does not exist");
  if (!std::filesystem::is_regular_file(model))
    throw InputError("model '" + model + "' is not a file (" + run_json + " names it)");
  const std::string got = file_hash(model);
  if (got != run["model_hash"].get<std::string>())
    throw InputError("model '" + model + "' is damaged: its hash is " + got + ", " + run_json +
                     " records " + run["model_hash"].get<std::string>());
}

std::vector<const sim::Dataset*> pointers(const std::vector<sim::Dataset>& d) {
  std::vector<const sim::Dataset*> p;
  for (const sim::Dataset& x : d) p.push_back(&x);
  return p;
}

void run_train(const TrainCli& o) {
  const sps::TrainSettings s = train_settings(o.settings);
  check_writable(o.out);
  const std::string model = sps::model_path_for(o.out);
  const std::vector<sim::Dataset> data = read_all(o.data);
  for (size_t i = 0; i < data.size(); ++i)
    if (data[i].settings.split == sim::Split::kTest)
      throw InputError("dataset '" + o.data[i] +
                       "' is a test-split dataset; train on a train split (tomsweep plan --split "
                       "train)");
  const bool tty = isatty(STDOUT_FILENO) != 0;
  ProgressBar bar("train", tty);
  std::printf("train: %s, lr %g, seed %llu, %zu dataset(s) -> %s\n", sps::arch_name(s.arch), s.lr,
              static_cast<unsigned long long>(s.seed), data.size(), model.c_str());
  std::fflush(stdout);
  sps::TrainHooks hooks;
  hooks.on_epoch = [&](const sps::EpochReport& r) {
    if (tty) bar.finish();
    std::printf(
        "epoch %3d/%d lr %.2e  loss target %.3f action %.3f position %.3f belief %.3f l1 %.3f "
        "l2 %.3f  "
        "val target %.3f action %.3f  %.0f samples/s  best %.3f@%d\n",
        r.epoch, r.max_epochs, r.lr, r.loss.target, r.loss.action, r.loss.position, r.loss.belief,
        r.loss.l1, r.loss.l2, r.val_target_accuracy, r.val_action_accuracy, r.samples_per_s,
        r.best_val_target_accuracy, r.best_epoch);
    std::fflush(stdout);
    if (tty) bar.update(r.epoch, r.max_epochs);
  };
  const nlohmann::json run = sps::train(s, pointers(data), model, o.checkpoint, hooks);
  bar.finish();
  nlohmann::json out = run;
  if (!run.contains("diverged")) out["model_hash"] = file_hash(model);  // eval verifies it
  if (run.contains("diverged")) {
    // An earlier run's model at this path would pass for this run's.
    std::error_code ec;
    std::filesystem::remove(model, ec);
    std::filesystem::remove(sps::model_sum_path(model), ec);
    out.erase("model");
  }
  write_json(out, o.out);
  if (run.contains("diverged")) {
    std::printf("train: diverged (%s); no model written -> %s\n", run["diverged"].dump().c_str(),
                o.out.c_str());
    return;
  }
  std::printf("train: %d epochs, best validation target accuracy %.3f at epoch %d -> %s\n",
              run["epochs_run"].get<int>(), run["best_val_target_accuracy"].get<double>(),
              run["best_epoch"].get<int>(), o.out.c_str());
}

std::string pct(const nlohmann::json& v) {
  if (!v.is_number()) return "-";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", 100.0 * v.get<double>());
  return buf;
}

// One line per condition and one per phase: accuracy, the four bounds, the
// motion observer and sample counts, in %.
void print_condition_table(const nlohmann::json& m, bool with_accuracy) {
  std::printf("%-22s %9s %7s %7s %8s %7s %7s %8s %8s\n", "condition / phase",
              with_accuracy ? "accuracy" : "", "bound", "history", "agnostic", "ceiling", "motion",
              "samples", "skipped");
  auto motion = [](const nlohmann::json& e) { return pct(e.value("motion", nlohmann::json())); };
  for (auto it = m["conditions"].begin(); it != m["conditions"].end(); ++it) {
    const auto& c = it.value();
    std::printf("%-22s %9s %7s %7s %8s %7s %7s %8d %8d\n", it.key().c_str(),
                with_accuracy ? pct(c.value("target_accuracy", nlohmann::json())).c_str() : "",
                pct(c["bound"]).c_str(), pct(c["bound_history"]).c_str(),
                pct(c["bound_agnostic"]).c_str(), pct(c["ceiling"]).c_str(), motion(c).c_str(),
                c["samples"].get<int>(), c["skipped"].get<int>());
    for (auto p = c["phases"].begin(); p != c["phases"].end(); ++p) {
      const auto& e = p.value();
      if (e["samples"].get<int>() == 0) continue;
      std::printf("  %-20s %9s %7s %7s %8s %7s %7s %8d\n", p.key().c_str(),
                  with_accuracy ? pct(e.value("target_accuracy", nlohmann::json())).c_str() : "",
                  pct(e["bound"]).c_str(), pct(e["bound_history"]).c_str(),
                  pct(e["bound_agnostic"]).c_str(), pct(e["ceiling"]).c_str(), motion(e).c_str(),
                  e["samples"].get<int>());
    }
  }
}

void run_bound(const BoundCli& o) {
  const sps::TrainSettings s = train_settings(o.settings);
  if (!o.out.empty()) check_writable(o.out);
  const std::vector<sim::Dataset> data = read_all(o.data);
  if (o.simulations != 0) {
    // Asked for by number: without such trajectories the bound would quietly
    // be of every trajectory (what a campaign's bound job wants when its
    // training actor is not among the test actors, as eval does).
    const std::set<uint32_t> held = sps::simulation_counts(pointers(data));
    if (!held.count(o.simulations))
      throw InputError("--simulations " + std::to_string(o.simulations) +
                       ": no trajectory of the data was made with that many (it holds " +
                       sps::counts_text(held) + ")");
  }
  const nlohmann::json m =
      sps::observer_bound(pointers(data), o.conditions, o.phases, s, s.seed, o.simulations);
  if (!o.out.empty()) write_json(m, o.out);
  print_condition_table(m, false);
  std::printf("ideal-observer bound (window %d, %s)%s%s\n", s.window,
              s.include_final ? "with the final step" : "without the final step",
              o.out.empty() ? "" : " -> ", o.out.c_str());
}

void run_eval(const EvalCli& o) {
  const sps::TrainSettings s = train_settings(o.settings);  // seed and threads
  if (!o.out.empty()) check_writable(o.out);
  verify_model(o.model);
  const std::vector<sim::Dataset> data = read_all(o.data);
  // Test-side readings given on the command line replace the model's.
  nlohmann::json readings = nlohmann::json::object();
  const nlohmann::json given = o.settings.given();
  for (const char* k : {"visible", "rest"})
    if (given.contains(k)) readings[k] = given.at(k);
  const nlohmann::json m = sps::evaluate(o.model, pointers(data), o.conditions, s.seed, s.threads,
                                         o.phases, readings, o.unchecked);
  if (!o.out.empty()) write_json(m, o.out);
  print_condition_table(m, true);
  auto num = [&](const char* k) {
    return m[k].is_null() ? std::string("-") : std::to_string(m[k].get<double>());
  };
  std::printf("next action %s, next position %s, belief KL %s%s%s\n",
              num("next_action_accuracy").c_str(), num("next_position_accuracy").c_str(),
              num("belief_kl").c_str(), o.out.empty() ? "" : " -> ", o.out.c_str());
}

// --conditions and --phases of eval and bound.
void add_condition_options(CLI::App* cmd, std::vector<std::string>& conditions,
                           std::vector<std::string>& phases) {
  cmd->add_option("--conditions", conditions, "Conditions (comma list) or all")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--phases", phases, "Phases (comma list: unseen, sighting, later, final) or all")
      ->delimiter(',')
      ->capture_default_str();
}

void add_train_command(CLI::App& app) {
  auto t = std::make_shared<TrainCli>();
  CLI::App* tr =
      app.add_subcommand("train", "Train the Social Perception System on trajectory datasets");
  tr->add_option("--data", t->data,
                 "Training dataset file (repeat for more; other-agent files train no belief head)")
      ->required();
  for (const SettingSpec& spec : sps::settings_table())
    t->settings.add(tr, sps::settings_table(), spec.name);
  retire_option(tr, "--val-maps", "--validation-maps", true);
  retire_option(tr, "--val-fraction", "--validation-fraction", true);
  retire_option(tr, "--no-final", "--no-include-final", false);
  tr->add_option("--checkpoint", t->checkpoint,
                 "Checkpoint directory (resume if it holds this run's checkpoint)");
  tr->add_option("-o,--output", t->out, "Run JSON; the model goes next to it (.pt)")->required();
  tr->callback([t] { run_train(*t); });
}

void add_eval_command(CLI::App& app) {
  auto e = std::make_shared<EvalCli>();
  CLI::App* ev = app.add_subcommand("eval", "Evaluate a trained SPS per test condition");
  ev->add_option("--model", e->model, "Run JSON written by train, or its .pt model")->required();
  ev->add_option("--data", e->data, "Test dataset file (repeat for more)")->required();
  add_condition_options(ev, e->conditions, e->phases);
  e->settings.add(ev, sps::settings_table(), "seed", "here only the distractor placement");
  e->settings.add(ev, sps::settings_table(), "threads");
  for (const char* key : {"visible", "rest"})
    e->settings.add(ev, sps::settings_table(), key,
                    "a test-side reading: replaces the model's own for this evaluation");
  ev->add_option("-o,--output", e->out, "Metrics JSON (without it, only the table is printed)");
  ev->add_flag("--unchecked", e->unchecked,
               "Evaluate a model without the checksum train writes beside it (MODEL.pt.sum)");
  ev->callback([e] { run_eval(*e); });
}

void add_bound_command(CLI::App& app) {
  auto b = std::make_shared<BoundCli>();
  CLI::App* bo = app.add_subcommand(
      "bound", "Ideal-observer bound per test condition and phase (no network needed)");
  bo->add_option("--data", b->data, "Test dataset file (repeat for more)")->required();
  add_condition_options(bo, b->conditions, b->phases);
  for (const char* key : {"window", "include_final", "min_history", "distractors"})
    b->settings.add(bo, sps::settings_table(), key);
  for (const std::string& key : sps::reading_keys())
    b->settings.add(bo, sps::settings_table(), key.c_str());
  b->settings.add(bo, sps::settings_table(), "seed",
                  "here only the distractor placement, as eval --seed");
  retire_option(bo, "--no-final", "--no-include-final", false);
  bo->add_option("--simulations", b->simulations,
                 "The training actor's simulations (base trajectories; 0: the data's first count)")
      ->capture_default_str();
  bo->add_option("-o,--output", b->out, "Bound JSON (without it, only the table is printed)");
  bo->callback([b] { run_bound(*b); });
}

}  // namespace

void add_sps_commands(CLI::App& app) {
  add_train_command(app);
  add_eval_command(app);
  add_bound_command(app);
}

}  // namespace tom::workers
