// tomsweep plan / inspect / render: the simulator's commands.
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>

#include <nlohmann/json.hpp>

#include "sim/base/error.h"
#include "sim/base/rng.h"
#include "sim/dataset.h"
#include "sim/episode_stats.h"
#include "sim/render.h"
#include "sim/settings.h"
#include "workers/cli/cli.h"
#include "workers/cli/cli_settings.h"
#include "workers/cli/progress.h"

namespace tom::workers {

namespace {

struct PlanOptions {
  int maps = 0;
  uint64_t seed = 0;
  int threads = 0;
  std::string split = "train";
  bool other = false;
  SettingOptions settings;  // the keys of sim::settings_table() plan can set
  std::string out;
};

// The dataset settings of `o`: its options over the sim defaults.
sim::DatasetSettings plan_settings(const PlanOptions& o) {
  sim::DatasetSettings s;
  s.maps = o.maps;
  s.seed = o.seed;
  s.split = sim::parse_split(o.split);
  s.own = !o.other;
  const nlohmann::json given = o.settings.given();
  for (auto it = given.begin(); it != given.end(); ++it) {
    if (it.key() == "simulations")  // a list here: one block of trajectories per count
      it.value().get_to(s.simulations);
    else
      sim::set_setting(s, it.key(), it.value(), option_name(it.key()));
  }
  sim::validate(s);
  return s;
}

void run_plan(const PlanOptions& o) {
  const sim::DatasetSettings s = plan_settings(o);
  if (o.threads < 0 || o.threads > 256)
    throw InputError("--threads must be in [0, 256] (got " + std::to_string(o.threads) + ")");
  check_writable(o.out);
  const auto t0 = std::chrono::steady_clock::now();
  ProgressBar bar("plan", isatty(STDERR_FILENO) != 0);
  sim::Dataset d =
      sim::generate_dataset(s, o.threads, [&](int done, int total) { bar.update(done, total); });
  bar.finish();
  sim::write_dataset(d, o.out);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const sim::EpisodeStats st = sim::episode_stats(d).front();
  std::printf("plan: %d trajectories on %d maps, mean steps %.2f, reached %.1f%%, %.2f s -> %s\n",
              st.trajectories, s.maps, st.mean_steps, 100.0 * st.reach_rate, secs, o.out.c_str());
}

void print_stats_row(const sim::EpisodeStats& s) {
  std::printf("%-8s %6d %8.1f%% %10.2f %12.1f %8d %14.2f %10.2f %12.2f %8d\n",
              s.simulations ? std::to_string(s.simulations).c_str() : "all", s.trajectories,
              100.0 * s.reach_rate, s.mean_steps, s.median_steps, s.out_of_view,
              s.mean_steps_out_of_view, s.entropy_start, s.entropy_first_seen, s.samples);
}

void run_inspect(const std::string& path) {
  const sim::Dataset d = sim::read_dataset(path);
  std::printf("dataset %s\n", path.c_str());
  std::printf("settings %s\n", sim::settings_to_json(d.settings).dump(2).c_str());
  std::printf("maps %zu, trajectories %zu, beliefs %s\n\n", d.maps.size(), d.trajectories.size(),
              d.has_beliefs() ? "yes" : "no (another agent's trajectories)");
  std::printf("%-8s %6s %9s %10s %12s %8s %14s %10s %12s %8s\n", "sims", "traj", "reached",
              "mean steps", "median steps", "hidden", "mean (hidden)", "H start", "H pre-seen",
              "samples");
  for (const auto& s : sim::episode_stats(d)) print_stats_row(s);
  std::printf(
      "\nsteps are counted at the cap (%d) for episodes that did not reach the target;\n"
      "'hidden' = target out of view at the start; H = mean belief entropy in bits.\n",
      d.settings.episode.step_cap);
}

struct RenderCli {
  std::string file;
  int map = 0;
  int trajectory = -1;
  int step = -1;
  bool belief = false;
  int distractors = 0;
  uint64_t seed = 1;
  std::string out;
};

void run_render(const RenderCli& o) {
  // Options that would be ignored or changed are refused (-1: not given).
  if (o.trajectory < -1)
    throw InputError("--trajectory " + std::to_string(o.trajectory) + ": must be >= 0");
  if (o.step < -1) throw InputError("--step " + std::to_string(o.step) + ": must be >= 0");
  if (o.distractors < 0)
    throw InputError("--distractors " + std::to_string(o.distractors) + ": must be >= 0");
  if (o.trajectory < 0 && (o.step >= 0 || o.belief))
    throw InputError(std::string(o.belief ? "--belief" : "--step") + " needs --trajectory");
  const sim::Dataset d = sim::read_dataset(o.file);
  if (d.maps.empty()) throw InputError(o.file + ": the dataset has no maps to render");
  if (o.map < 0 || o.map >= static_cast<int>(d.maps.size()))
    throw InputError("--map " + std::to_string(o.map) + ": the dataset has maps 0.." +
                     std::to_string(d.maps.size() - 1));
  const sim::Map& map = d.maps[static_cast<size_t>(o.map)];
  const sim::Trajectory* t = nullptr;
  if (o.trajectory >= 0) {
    int j = 0;
    for (const auto& tr : d.trajectories)
      if (static_cast<int>(tr.map) == o.map && j++ == o.trajectory) t = &tr;
    if (!t)
      throw InputError("--trajectory " + std::to_string(o.trajectory) + ": map " +
                       std::to_string(o.map) + " has " + std::to_string(j) + " trajectories");
  }
  if (t && o.step > t->steps())
    throw InputError("--step " + std::to_string(o.step) + ": trajectory " +
                     std::to_string(o.trajectory) + " has steps 0.." + std::to_string(t->steps()));
  sim::RenderOptions ro;
  ro.step = o.step;
  ro.belief = o.belief;
  if (o.distractors > 0) {
    // Distractors on free cells that are neither the target nor visited so far.
    if (!t) throw InputError("--distractors needs --trajectory");
    const int step = o.step < 0 ? t->steps() : o.step;
    std::vector<int> pool;
    for (int c : map.free_cells()) {
      bool used = c == t->target;
      for (int i = 0; i <= step; ++i) used = used || t->positions[static_cast<size_t>(i)] == c;
      if (!used) pool.push_back(c);
    }
    if (o.distractors > static_cast<int>(pool.size()))
      throw InputError("--distractors " + std::to_string(o.distractors) + ": only " +
                       std::to_string(pool.size()) + " free cells are left at that step");
    sim::Rng rng(o.seed);
    for (int k = 0; k < o.distractors && !pool.empty(); ++k) {
      const size_t i = rng.below(static_cast<uint32_t>(pool.size()));
      ro.distractors.push_back(pool[i]);
      pool.erase(pool.begin() + static_cast<long>(i));
    }
  }
  const std::string svg = sim::render_svg(map, t, ro);
  check_writable(o.out, false);  // written in place: -o /dev/stdout works
  std::ofstream out(o.out);
  out << svg;
  if (!out) throw IoError("cannot write '" + o.out + "'");
  std::printf("render: map %d%s -> %s\n", o.map,
              t ? (", trajectory " + std::to_string(o.trajectory)).c_str() : "", o.out.c_str());
}

// Every key of sim::settings_table() that is a field of the dataset's
// settings, as an option of `plan`, and the spellings plan had before.
void add_plan_settings(CLI::App* p, SettingOptions& settings) {
  for (const SettingSpec& spec : sim::settings_table()) {
    sim::DatasetSettings probe;
    if (!sim::set_setting(probe, spec.name, spec.fallback, spec.name)) continue;  // test_maps
    const bool list = std::string(spec.name) == "simulations";
    settings.add(p, sim::settings_table(), spec.name,
                 list ? "a comma list: one block of trajectories per count" : "", list);
  }
  retire_option(p, "--sims", "--simulations", true);
  retire_option(p, "--size", "--width and --height", true);
  retire_option(p, "--view-radius", "--radius", true);
}

}  // namespace

void add_sim_commands(CLI::App& app) {
  auto plan = std::make_shared<PlanOptions>();
  CLI::App* p = app.add_subcommand("plan", "Generate a trajectory dataset with the POMCP actor");
  p->add_option("--maps", plan->maps, "Number of maps in the set")->required();
  p->add_option("--seed", plan->seed, "Seed of the map set")->required();
  p->add_option("--threads", plan->threads, "OpenMP threads (0 = one per core)")
      ->capture_default_str();
  p->add_option("--split", plan->split, "Seed range: train or test")->capture_default_str();
  add_plan_settings(p, plan->settings);
  p->add_flag("--other", plan->other, "Mark as observed from another agent (beliefs not stored)");
  p->add_option("-o,--output", plan->out, "Output dataset file")->required();
  p->callback([plan] { run_plan(*plan); });

  auto file = std::make_shared<std::string>();
  CLI::App* i = app.add_subcommand("inspect", "Print a dataset's header settings and statistics");
  i->add_option("file", *file, "Dataset file")->required();
  i->callback([file] { run_inspect(*file); });

  auto r = std::make_shared<RenderCli>();
  CLI::App* rc = app.add_subcommand("render", "Draw a map and a trajectory as SVG");
  rc->add_option("file", r->file, "Dataset file")->required();
  rc->add_option("--map", r->map, "Map index")->required();
  rc->add_option("--trajectory", r->trajectory, "Trajectory index on that map");
  rc->add_option("--step", r->step, "Current step (default: the last)");
  rc->add_flag("--belief", r->belief, "Overlay the actor's belief as a heat map");
  rc->add_option("--distractors", r->distractors,
                 "Draw this many distractors (avoid-visited rule)");
  rc->add_option("--seed", r->seed, "Seed of the distractor placement")->capture_default_str();
  rc->add_option("-o,--output", r->out, "Output SVG file")->required();
  rc->callback([r] { run_render(*r); });
}

}  // namespace tom::workers
