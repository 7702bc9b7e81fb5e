// tomsweep train / eval: the Social Perception System's commands (sps/api.h).
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>

#include <nlohmann/json.hpp>

#include "sim/dataset.h"
#include "sim/error.h"
#include "sps/api.h"
#include "workers/cli.h"
#include "workers/progress.h"

namespace tom::workers {

namespace {

struct TrainCli {
  std::vector<std::string> data;
  std::string arch = "bel";
  std::string reduction;
  std::string distractors;
  std::string reg_preset;
  bool no_final = false;
  sps::TrainSettings s;
  std::string checkpoint;
  std::string out;
};

struct EvalCli {
  std::string model;
  std::vector<std::string> data;
  std::vector<std::string> conditions{"all"};
  std::vector<std::string> phases{"all"};
  uint64_t seed = 1;
  int threads = 1;
  std::string out;
};

struct BoundCli {
  std::vector<std::string> data;
  std::vector<std::string> conditions{"all"};
  std::vector<std::string> phases{"all"};
  std::string distractors;
  bool no_final = false;
  sps::TrainSettings s;
  uint64_t seed = 1;
  uint32_t simulations = 0;
  std::string out;
};

// Writes `j` to `path` atomically (temporary file + rename).
void write_json(const nlohmann::json& j, const std::string& path) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::trunc);
    if (!f) throw IoError("output '" + path + "' cannot be written");
    f << j.dump(2) << "\n";
    if (!f) throw IoError("output '" + path + "' cannot be written");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw IoError("output '" + path + "' cannot be written: " + ec.message());
}

void check_writable(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw InputError("output '" + path + "' is a folder; give a file name");
  const std::string probe = path + ".probe";
  std::FILE* f = std::fopen(probe.c_str(), "wb");
  if (!f) throw InputError("output '" + path + "' is not writable");
  std::fclose(f);
  std::remove(probe.c_str());
}

std::vector<sim::Dataset> read_all(const std::vector<std::string>& paths) {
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

void run_train(TrainCli& o) {
  o.s.arch = sps::parse_arch(o.arch);
  if (!o.reg_preset.empty()) sps::apply_reg_preset(o.reg_preset, &o.s);
  if (!o.reduction.empty()) o.s.reduction = sps::parse_reduction(o.reduction);
  if (o.no_final) o.s.include_final = false;
  if (!o.distractors.empty()) o.s.distractors = sps::parse_distractor_rule(o.distractors);
  sps::validate(o.s);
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
  std::printf("train: %s, lr %g, seed %llu, %zu dataset(s) -> %s\n", sps::arch_name(o.s.arch),
              o.s.lr, static_cast<unsigned long long>(o.s.seed), data.size(), model.c_str());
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
  const nlohmann::json run = sps::train(o.s, pointers(data), model, o.checkpoint, hooks);
  bar.finish();
  nlohmann::json out = run;
  if (!run.contains("diverged")) out["model_hash"] = file_hash(model);  // eval verifies it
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

// One line per condition and one per phase: accuracy / window bound
// (history bound) and sample counts, in %.
void print_condition_table(const nlohmann::json& m, bool with_accuracy) {
  std::printf("%-22s %9s %7s %7s %8s %7s %8s %8s\n", "condition / phase",
              with_accuracy ? "accuracy" : "", "bound", "history", "agnostic", "ceiling", "samples",
              "skipped");
  for (auto it = m["conditions"].begin(); it != m["conditions"].end(); ++it) {
    const auto& c = it.value();
    std::printf("%-22s %9s %7s %7s %8s %7s %8d %8d\n", it.key().c_str(),
                with_accuracy ? pct(c.value("target_accuracy", nlohmann::json())).c_str() : "",
                pct(c["bound"]).c_str(), pct(c["bound_history"]).c_str(),
                pct(c["bound_agnostic"]).c_str(), pct(c["ceiling"]).c_str(),
                c["samples"].get<int>(), c["skipped"].get<int>());
    for (auto p = c["phases"].begin(); p != c["phases"].end(); ++p) {
      const auto& e = p.value();
      if (e["samples"].get<int>() == 0) continue;
      std::printf("  %-20s %9s %7s %7s %8s %7s %8d\n", p.key().c_str(),
                  with_accuracy ? pct(e.value("target_accuracy", nlohmann::json())).c_str() : "",
                  pct(e["bound"]).c_str(), pct(e["bound_history"]).c_str(),
                  pct(e["bound_agnostic"]).c_str(), pct(e["ceiling"]).c_str(),
                  e["samples"].get<int>());
    }
  }
}

void run_bound(BoundCli& o) {
  if (!o.distractors.empty()) o.s.distractors = sps::parse_distractor_rule(o.distractors);
  if (o.no_final) o.s.include_final = false;
  sps::validate(o.s);
  check_writable(o.out);
  const std::vector<sim::Dataset> data = read_all(o.data);
  const nlohmann::json m =
      sps::observer_bound(pointers(data), o.conditions, o.phases, o.s, o.seed, o.simulations);
  write_json(m, o.out);
  print_condition_table(m, false);
  std::printf("ideal-observer bound (window %d, %s) -> %s\n", o.s.window,
              o.s.include_final ? "with the final step" : "without the final step", o.out.c_str());
}

void run_eval(const EvalCli& o) {
  check_writable(o.out);
  verify_model(o.model);
  const std::vector<sim::Dataset> data = read_all(o.data);
  const nlohmann::json m =
      sps::evaluate(o.model, pointers(data), o.conditions, o.seed, o.threads, o.phases);
  write_json(m, o.out);
  print_condition_table(m, true);
  auto num = [&](const char* k) {
    return m[k].is_null() ? std::string("-") : std::to_string(m[k].get<double>());
  };
  std::printf("next action %s, next position %s, belief KL %s -> %s\n",
              num("next_action_accuracy").c_str(), num("next_position_accuracy").c_str(),
              num("belief_kl").c_str(), o.out.c_str());
}

}  // namespace

void add_sps_commands(CLI::App& app) {
  auto t = std::make_shared<TrainCli>();
  CLI::App* tr =
      app.add_subcommand("train", "Train the Social Perception System on trajectory datasets");
  tr->add_option("--data", t->data,
                 "Training dataset file (repeat for more; other-agent files train no belief head)")
      ->required();
  tr->add_option("--arch", t->arch, "bel or nobel")->capture_default_str();
  tr->add_option("--lr", t->s.lr, "Adam learning rate")->capture_default_str();
  tr->add_option("--seed", t->s.seed, "Seed: weights, shuffling, distractors, validation split")
      ->capture_default_str();
  tr->add_option("--max-epochs", t->s.max_epochs, "Epoch cap")->capture_default_str();
  tr->add_option("--patience", t->s.patience,
                 "Epochs without a better validation accuracy before stopping")
      ->capture_default_str();
  tr->add_option("--min-epochs", t->s.min_epochs, "Never stop early before this epoch")
      ->capture_default_str();
  tr->add_option("--batch", t->s.batch, "Batch size")->capture_default_str();
  CLI::Option* l1 = tr->add_option("--l1", t->s.l1, "L1 coefficient")->capture_default_str();
  CLI::Option* l2 = tr->add_option("--l2", t->s.l2, "L2 coefficient")->capture_default_str();
  CLI::Option* red = tr->add_option("--reduction", t->reduction,
                                    "L1/L2 normalisation: sum, mean or layer-mean (default sum)");
  tr->add_option("--min-history", t->s.min_history,
                 "Keep samples with at least this many past steps")
      ->capture_default_str();
  tr->add_option("--distractors", t->distractors,
                 "Distractor cells: any-free (default) or avoid-visited");
  tr->add_option("--window", t->s.window, "Past steps in the input (1..step cap)")
      ->capture_default_str();
  tr->add_flag("--no-final", t->no_final,
               "Leave out the sample at t = T (the actor on the target)");
  tr->add_flag(
        "--symmetry,!--no-symmetry", t->s.symmetry,
        "Augment with the map's 8 rotations and reflections (one drawn per sample and epoch)")
      ->capture_default_str();
  tr->add_option("--dropout", t->s.dropout,
                 "Dropout before the map heads' linear layers in training (0..0.9)")
      ->capture_default_str();
  tr->add_option("--reg-preset", t->reg_preset,
                 "L1/L2 preset: paper (summed 5e-3/1e-3, the default) or light (summed 5e-4/1e-4); "
                 "not with --l1/--l2/--reduction")
      ->excludes(l1)
      ->excludes(l2)
      ->excludes(red);
  tr->add_option("--val-maps", t->s.validation_maps, "Validation maps (0: use --val-fraction)")
      ->capture_default_str();
  tr->add_option("--val-fraction", t->s.validation_fraction,
                 "Share of training maps used for validation")
      ->capture_default_str();
  tr->add_option("--threads", t->s.threads, "LibTorch intra-op threads")->capture_default_str();
  tr->add_option("--checkpoint", t->checkpoint,
                 "Checkpoint directory (resume if it holds this run's checkpoint)");
  tr->add_option("-o,--output", t->out, "Run JSON; the model goes next to it (.pt)")->required();
  tr->callback([t] { run_train(*t); });

  auto e = std::make_shared<EvalCli>();
  CLI::App* ev = app.add_subcommand("eval", "Evaluate a trained SPS per test condition");
  ev->add_option("--model", e->model, "Run JSON written by train, or its .pt model")->required();
  ev->add_option("--data", e->data, "Test dataset file (repeat for more)")->required();
  ev->add_option("--conditions", e->conditions, "Conditions (comma list) or all")
      ->delimiter(',')
      ->capture_default_str();
  ev->add_option("--phases", e->phases,
                 "Phases (comma list: unseen, sighting, later, final) or all")
      ->delimiter(',')
      ->capture_default_str();
  ev->add_option("--seed", e->seed, "Seed of the distractor placement")->capture_default_str();
  ev->add_option("--threads", e->threads, "LibTorch intra-op threads")->capture_default_str();
  ev->add_option("-o,--output", e->out, "Metrics JSON")->required();
  ev->callback([e] { run_eval(*e); });

  auto b = std::make_shared<BoundCli>();
  CLI::App* bo = app.add_subcommand(
      "bound", "Ideal-observer bound per test condition and phase (no network needed)");
  bo->add_option("--data", b->data, "Test dataset file (repeat for more)")->required();
  bo->add_option("--conditions", b->conditions, "Conditions (comma list) or all")
      ->delimiter(',')
      ->capture_default_str();
  bo->add_option("--phases", b->phases,
                 "Phases (comma list: unseen, sighting, later, final) or all")
      ->delimiter(',')
      ->capture_default_str();
  bo->add_option("--window", b->s.window, "Past steps the observer sees (1..step cap)")
      ->capture_default_str();
  bo->add_flag("--no-final", b->no_final, "Leave out the sample at t = T");
  bo->add_option("--min-history", b->s.min_history,
                 "Keep samples with at least this many past steps")
      ->capture_default_str();
  bo->add_option("--distractors", b->distractors,
                 "Distractor cells: any-free (default) or avoid-visited");
  bo->add_option("--seed", b->seed, "Seed of the distractor placement (as eval --seed)")
      ->capture_default_str();
  bo->add_option("--simulations", b->simulations,
                 "The training actor's simulations (base trajectories; 0: the data's first count)")
      ->capture_default_str();
  bo->add_option("-o,--output", b->out, "Bound JSON")->required();
  bo->callback([b] { run_bound(*b); });
}

}  // namespace tom::workers
