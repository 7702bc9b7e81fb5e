// tomsweep plan / inspect / render: the simulator's commands.
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>

#include <nlohmann/json.hpp>

#include "sim/dataset.h"
#include "sim/error.h"
#include "sim/render.h"
#include "sim/rng.h"
#include "sim/stats.h"
#include "workers/cli.h"
#include "workers/progress.h"

namespace tom::workers {

namespace {

// Fails early, before hours of work, if `path` cannot be created.
void check_writable(const std::string& path) {
  const std::string probe = path + ".tmp";
  std::FILE* f = std::fopen(probe.c_str(), "wb");
  if (!f) throw InputError("output '" + path + "' is not writable");
  std::fclose(f);
  std::remove(probe.c_str());
}

struct PlanOptions {
  int maps = 0;
  uint64_t seed = 0;
  std::vector<int> sims{250};
  int trajectories = 30;
  int threads = 0;
  std::string split = "train";
  std::string rollout = "toward-sample";
  double detection = 1.0;
  int step_cap = 60;
  int size = 11;
  int radius = 2;
  bool occlusion = false;
  bool other = false;
  std::string out;
};

void run_plan(const PlanOptions& o) {
  sim::DatasetSettings s;
  s.maps = o.maps;
  s.seed = o.seed;
  s.simulations = o.sims;
  s.trajectories = o.trajectories;
  s.split = sim::parse_split(o.split);
  s.planner.rollout = sim::parse_rollout(o.rollout);
  s.episode.detection = o.detection;
  s.episode.step_cap = o.step_cap;
  s.map.width = s.map.height = o.size;
  s.view.radius = o.radius;
  s.view.occlusion = o.occlusion;
  s.own = !o.other;
  sim::validate(s);
  if (o.threads < 0)
    throw InputError("--threads must be >= 0 (got " + std::to_string(o.threads) + ")");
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
  const sim::Dataset d = sim::read_dataset(o.file);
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
  sim::RenderOptions ro;
  ro.step = o.step;
  ro.belief = o.belief;
  if (o.distractors > 0) {
    // Distractors on free cells that are neither the target nor visited so far.
    if (!t) throw InputError("--distractors needs --trajectory");
    const int step = o.step < 0 ? t->steps() : std::min(o.step, t->steps());
    std::vector<int> pool;
    for (int c : map.free_cells()) {
      bool used = c == t->target;
      for (int i = 0; i <= step; ++i) used = used || t->positions[static_cast<size_t>(i)] == c;
      if (!used) pool.push_back(c);
    }
    sim::Rng rng(o.seed);
    for (int k = 0; k < o.distractors && !pool.empty(); ++k) {
      const size_t i = rng.below(static_cast<uint32_t>(pool.size()));
      ro.distractors.push_back(pool[i]);
      pool.erase(pool.begin() + static_cast<long>(i));
    }
  }
  const std::string svg = sim::render_svg(map, t, ro);
  check_writable(o.out);
  std::ofstream out(o.out);
  out << svg;
  if (!out) throw IoError("cannot write '" + o.out + "'");
  std::printf("render: map %d%s -> %s\n", o.map,
              t ? (", trajectory " + std::to_string(o.trajectory)).c_str() : "", o.out.c_str());
}

}  // namespace

void add_sim_commands(CLI::App& app) {
  auto plan = std::make_shared<PlanOptions>();
  CLI::App* p = app.add_subcommand("plan", "Generate a trajectory dataset with the POMCP actor");
  p->add_option("--maps", plan->maps, "Number of maps in the set")->required();
  p->add_option("--seed", plan->seed, "Seed of the map set")->required();
  p->add_option("--sims", plan->sims,
                "Simulations per step (a list: one block of trajectories each)")
      ->delimiter(',')
      ->capture_default_str();
  p->add_option("--trajectories", plan->trajectories, "Trajectories per map and simulation count")
      ->capture_default_str();
  p->add_option("--threads", plan->threads, "OpenMP threads (0 = one per core)")
      ->capture_default_str();
  p->add_option("--split", plan->split, "Seed range: train or test")->capture_default_str();
  p->add_option("--rollout", plan->rollout, "Rollout policy: toward-sample or random")
      ->capture_default_str();
  p->add_option("--detection", plan->detection, "Detection probability inside the view")
      ->capture_default_str();
  p->add_option("--step-cap", plan->step_cap, "Step cap per episode")->capture_default_str();
  p->add_option("--size", plan->size, "Map width and height")->capture_default_str();
  p->add_option("--view-radius", plan->radius, "Field-of-view radius (2 = 5x5)")
      ->capture_default_str();
  p->add_flag("--occlusion", plan->occlusion, "Walls block the line of sight");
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
