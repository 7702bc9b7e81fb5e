#include "sps/pipeline.h"

#include <malloc.h>
#include <algorithm>
#include <cmath>
#include <mutex>
#include <string>

#include "sim/base/error.h"
#include "sps/encoding.h"

namespace tom::sps {

namespace {

// Stream indices for derive_seed(settings.seed, ·): each random use has its own.
constexpr uint64_t kSplitStream = 1;
constexpr uint64_t kAugmentStream = 3;
constexpr uint64_t kValidationStream = 4;

// Fills row `row` of `b` with sample `r` and its objects, seen through
// symmetry `sym` (0: as recorded). `scratch` holds one input.
void fill_row(const Corpus& c, const SampleRef& r, const Objects& objects, int window,
              InputAction input, int sym, int64_t row, Batch& b, float* scratch) {
  const sim::Trajectory& tr = c.traj(r);
  const int planes = planes_for(window);
  float* x = b.x.data_ptr<float>() + row * planes * c.cells;
  encode(c.map(r), tr, r.t, objects, window, x, input);
  int target = tr.target, action = action_label(tr, r.t, input),
      position = position_label(tr, r.t, input);
  if (sym != 0) {
    transform_input(sym, c.height, c.width, planes, x, scratch);
    target = transform_cell(sym, c.height, c.width, target);
    position = transform_cell(sym, c.height, c.width, position);
    action = transform_action(sym, action);
  }
  b.target.data_ptr<int64_t>()[row] = target;
  b.action.data_ptr<int64_t>()[row] = action;
  b.position.data_ptr<int64_t>()[row] = position;
  float* bel = b.belief.data_ptr<float>() + row * c.cells;
  if (c.has_beliefs(r)) {
    std::copy(tr.belief(r.t, c.cells), tr.belief(r.t, c.cells) + c.cells, bel);
    transform_cells(sym, c.height, c.width, bel, scratch);
    b.belief_mask.data_ptr<float>()[row] = 1.0f;
  } else {
    std::fill(bel, bel + c.cells, 0.0f);
    b.belief_mask.data_ptr<float>()[row] = 0.0f;
  }
}

}  // namespace

void keep_freed_memory() {
  static std::once_flag once;
  std::call_once(once, [] {
    mallopt(M_MMAP_THRESHOLD, 32 << 20);  // glibc's largest on 64-bit
    mallopt(M_TRIM_THRESHOLD, 1 << 30);
  });
}

Batch make_batch(int64_t n, const Corpus& c, int window) {
  Batch b;
  b.x = torch::empty({n, planes_for(window), c.height, c.width});
  b.target = torch::empty({n}, torch::kInt64);
  b.action = torch::empty({n}, torch::kInt64);
  b.position = torch::empty({n}, torch::kInt64);
  b.belief = torch::empty({n, static_cast<int64_t>(c.cells)});
  b.belief_mask = torch::empty({n});
  return b;
}

Batch slice(const Batch& b, int64_t from, int64_t to) {
  return Batch{b.x.slice(0, from, to),      b.target.slice(0, from, to),
               b.action.slice(0, from, to), b.position.slice(0, from, to),
               b.belief.slice(0, from, to), b.belief_mask.slice(0, from, to)};
}

Batch encode_all(const Corpus& c, const PlacedSet& s, int window, InputAction input) {
  Batch b = make_batch(static_cast<int64_t>(s.refs.size()), c, window);
  std::vector<float> scratch(static_cast<size_t>(planes_for(window) * c.cells));
  for (size_t i = 0; i < s.refs.size(); ++i)
    fill_row(c, s.refs[i], s.objects[i], window, input, 0, static_cast<int64_t>(i), b,
             scratch.data());
  return b;
}

TrainData prepare_training(const TrainSettings& settings, const Corpus& corpus) {
  TrainData d;
  d.symmetries = settings.symmetry ? symmetry_count(corpus.height, corpus.width) : 1;
  // Validation split by map: a seeded shuffle of every (dataset, map) pair.
  std::vector<std::pair<int, int>> maps;
  for (size_t i = 0; i < corpus.data.size(); ++i) {
    for (size_t m = 0; m < corpus.data[i]->maps.size(); ++m)
      maps.emplace_back(static_cast<int>(i), static_cast<int>(m));
  }
  const int total_maps = static_cast<int>(maps.size());
  const int n_val =
      settings.validation_maps > 0
          ? settings.validation_maps
          : std::max(1, static_cast<int>(std::lround(settings.validation_fraction * total_maps)));
  if (n_val >= total_maps) {
    throw InputError("validation split takes " + std::to_string(n_val) + " of " +
                     std::to_string(total_maps) +
                     " training maps; at least one must stay for training");
  }
  {
    sim::Rng split_rng(sim::derive_seed(settings.seed, kSplitStream));
    for (int i = total_maps - 1; i > 0; --i) {
      std::swap(maps[static_cast<size_t>(i)], maps[split_rng.below(static_cast<uint32_t>(i + 1))]);
    }
  }
  d.val_maps = std::set<std::pair<int, int>>(maps.begin(), maps.begin() + n_val);

  const SampleOptions sample_opt = sample_options(settings);
  std::vector<SampleRef> all, val_refs;
  for (size_t i = 0; i < corpus.data.size(); ++i) {
    append_samples(*corpus.data[i], static_cast<int>(i), sample_opt, 0, &all);
  }
  const Condition global = parse_condition("global");
  for (const SampleRef& r : all) {
    // A sample whose map leaves no room for three distractors is never usable.
    sim::Rng probe(0);
    Objects o;
    const StepContext ctx =
        step_context(corpus.map(r), corpus.view(r), corpus.traj(r), r.t, settings.window);
    if (!place_objects(global, settings.distractors, corpus.map(r), corpus.traj(r), r.t, ctx, probe,
                       &o, settings.rest)) {
      ++d.unplaceable;
      continue;
    }
    (d.val_maps.count({r.dataset, static_cast<int>(corpus.traj(r).map)}) ? val_refs : d.train_refs)
        .push_back(r);
  }
  if (d.train_refs.empty() || val_refs.empty()) {
    throw InputError("training data give no samples for " +
                     std::string(d.train_refs.empty() ? "training" : "validation") +
                     " (min_history " + std::to_string(settings.min_history) + ")");
  }
  d.val_set = place_all(corpus, val_refs, global, settings,
                        sim::derive_seed(settings.seed, kValidationStream), false);
  d.val = encode_all(corpus, d.val_set, settings.window, settings.input_action);
  return d;
}

uint64_t augment_seed(const TrainSettings& s, int epoch) {
  return sim::derive_seed(sim::derive_seed(s.seed, kAugmentStream), static_cast<uint64_t>(epoch));
}

void shuffle_order(sim::Rng& rng, int64_t samples, std::vector<int64_t>* order) {
  order->resize(static_cast<size_t>(samples));
  for (int64_t i = 0; i < samples; ++i) (*order)[static_cast<size_t>(i)] = i;
  for (int64_t i = samples - 1; i > 0; --i) {
    std::swap((*order)[static_cast<size_t>(i)], (*order)[rng.below(static_cast<uint32_t>(i + 1))]);
  }
}

void fill_train_batch(const Corpus& c, const TrainData& d, const TrainSettings& s,
                      const std::vector<int64_t>& order, int64_t from, int64_t n, uint64_t aug_seed,
                      Batch* buf, float* scratch) {
  const Condition global = parse_condition("global");
  for (int64_t k = 0; k < n; ++k) {
    // With one draw per sample, idx is the sample: the same bytes as before
    // the setting existed.
    const int64_t idx = order[static_cast<size_t>(from + k)];
    const SampleRef& r = d.train_refs[static_cast<size_t>(idx) % d.train_refs.size()];
    const StepContext ctx = step_context(c.map(r), c.view(r), c.traj(r), r.t, s.window);
    sim::Rng rng(sim::derive_seed(aug_seed, static_cast<uint64_t>(idx)));
    Objects o;
    place_objects(global, s.distractors, c.map(r), c.traj(r), r.t, ctx, rng, &o, s.rest);
    const int sym =
        d.symmetries > 1 ? static_cast<int>(rng.below(static_cast<uint32_t>(d.symmetries))) : 0;
    fill_row(c, r, o, s.window, s.input_action, sym, k, *buf, scratch);
  }
}

}  // namespace tom::sps
