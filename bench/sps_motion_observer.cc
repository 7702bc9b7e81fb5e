// How much of the later phase can an observer of the input window get from
// the actor's motion alone? (docs/fidelity.md, "The later phase".)
//
// The bounds of `tomsweep bound` count a later-phase sample (after the
// sighting step, before the actor stands on the target) as known. This
// program asks what an observer of the same input actually gets there. On
// the `global` condition's placement (the seed eval and bound use), for the
// samples of each phase, it scores two observers that pick uniformly among
// the objects they cannot rule out:
//   seen-before   objects in cells viewed within the window before step t
//                 (a later-phase target was seen at the sighting step);
//   motion        of those, the ones every move since the object first came
//                 into view within the window has brought closer (the
//                 actor walks a shortest path to a target it has seen).
// It also counts how often the target itself passes the motion rule.
//
// Run: build/bench/sps_motion_observer --data test.tsds [--data more.tsds]
//        [--window 5] [--seed 1]
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "sim/base/error.h"
#include "sim/dataset.h"
#include "sps/api.h"
#include "sps/encoding.h"
#include "sps/placement.h"
#include "sps/samples.h"

namespace {

using namespace tom;

struct Score {
  double seen_before = 0, motion = 0, target_passes = 0, candidates = 0, agnostic = 0, combined = 0;
  int n = 0;
};

int run(int argc, char** argv) {
  std::vector<std::string> paths;
  int window = sps::kDefaultWindow;
  uint64_t seed = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--data" && i + 1 < argc) {
      paths.emplace_back(argv[++i]);
    } else if (a == "--window" && i + 1 < argc) {
      window = std::atoi(argv[++i]);
    } else if (a == "--seed" && i + 1 < argc) {
      seed = std::strtoull(argv[++i], nullptr, 10);
    } else {
      std::fprintf(stderr, "sps_motion_observer: unknown argument '%s'\n", a.c_str());
      return 2;
    }
  }
  if (paths.empty()) {
    std::fprintf(stderr, "sps_motion_observer: give --data FILE\n");
    return 2;
  }
  std::vector<sim::Dataset> data;
  for (const std::string& p : paths) data.push_back(sim::read_dataset(p));
  std::vector<const sim::Dataset*> ptrs;
  for (const sim::Dataset& d : data) ptrs.push_back(&d);
  const sps::Corpus corpus = sps::make_corpus(ptrs, "motion");
  sps::check_window(corpus, window, "motion");
  sps::TrainSettings s;
  s.window = window;
  const sps::SampleOptions opt = sps::sample_options(s);
  const sps::EvalPools pools = sps::eval_pools(corpus, opt, sps::first_simulations(corpus));
  const sps::Condition global = sps::parse_conditions({"global"}, ptrs).front();
  const sps::PlacedSet placed =
      sps::place_all(corpus, pools.base, global, s, sps::condition_seed(seed, global.name), false);

  Score by_phase[sps::kPhases];
  for (size_t i = 0; i < placed.refs.size(); ++i) {
    const sps::SampleRef& r = placed.refs[i];
    const sim::Trajectory& tr = corpus.traj(r);
    const sim::Map& map = corpus.map(r);
    const sim::FieldOfView& view = corpus.view(r);
    const sps::StepContext ctx = sps::step_context(map, view, tr, r.t, window);
    const sps::Objects& o = placed.objects[i];
    const int t = r.t;
    auto seen_before = [&](size_t cell) { return ctx.window_viewed_before[cell] != 0; };
    auto motion = [&](size_t c) {
      return sps::approached_since_seen(c, ctx, map, view, tr, t, window);
    };
    const auto motion_candidates = std::count_if(
        o.cells.begin(), o.cells.end(), [&](int c) { return motion(static_cast<size_t>(c)); });
    const double by_motion = sps::uniform_among(o, tr.target, motion);
    // Not told the phase: the objects not viewed before t within the window.
    const double agnostic =
        sps::uniform_among(o, tr.target, [&](size_t c) { return !seen_before(c); });
    Score& sc = by_phase[static_cast<int>(placed.phases[i])];
    sc.seen_before += sps::uniform_among(o, tr.target, seen_before);
    sc.motion += by_motion;
    sc.candidates += static_cast<double>(motion_candidates);
    sc.agnostic += agnostic;
    sc.combined += sps::motion_observer(o, tr.target, ctx, map, view, tr, t, window);
    sc.target_passes += motion(static_cast<size_t>(tr.target)) ? 1 : 0;
    ++sc.n;
  }
  std::printf("window %d, seed %llu, %zu samples\n", window, static_cast<unsigned long long>(seed),
              placed.refs.size());
  std::printf("%-9s %8s %12s %8s %12s %14s %9s %9s\n", "phase", "samples", "seen-before", "motion",
              "candidates", "target passes", "agnostic", "combined");
  Score all;
  for (int p = 0; p < sps::kPhases; ++p) {
    const Score& sc = by_phase[p];
    if (sc.n == 0) continue;
    std::printf("%-9s %8d %11.1f%% %7.1f%% %12.2f %13.1f%% %8.1f%% %8.1f%%\n",
                sps::phase_name(static_cast<sps::Phase>(p)), sc.n, 100 * sc.seen_before / sc.n,
                100 * sc.motion / sc.n, sc.candidates / sc.n, 100 * sc.target_passes / sc.n,
                100 * sc.agnostic / sc.n, 100 * sc.combined / sc.n);
    all.agnostic += sc.agnostic;
    all.combined += sc.combined;
    all.n += sc.n;
  }
  std::printf("%-9s %8d %11s %8s %12s %14s %8.1f%% %8.1f%%\n", "global", all.n, "", "", "", "",
              100 * all.agnostic / all.n, 100 * all.combined / all.n);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const tom::InputError& e) {
    std::fprintf(stderr, "sps_motion_observer: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sps_motion_observer: %s\n", e.what());
    return 1;
  }
}
