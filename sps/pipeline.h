// The trainer's data side: the validation split, the training samples and
// how one training batch is filled (shuffle order, distractors, symmetry).
// Private header (torch); shared by train() and the benchmarks in bench/ so
// that they feed the network exactly what a real run feeds it.
#pragma once

#include <set>
#include <utility>
#include <vector>

#include "sim/base/rng.h"
#include "sps/api.h"
#include "sps/loss.h"
#include "sps/placement.h"
#include "sps/samples.h"

namespace tom::sps {

// Tells the C allocator to keep freed memory for reuse instead of giving it
// back to the kernel (no trimming of the heap's top below 1 GiB, blocks up to
// 32 MiB from the heap). With glibc's defaults a training step's ~8 MB of
// temporaries are returned and faulted in again every step: ~2,000 page
// faults per step, half of the step's time (docs/performance.md). The
// process then holds its peak heap. Idempotent, thread-safe; no effect on
// any result.
void keep_freed_memory();

// The samples of one training run, fixed by the settings and the corpus.
struct TrainData {
  std::vector<SampleRef> train_refs;       // in corpus order; batches index it
  std::set<std::pair<int, int>> val_maps;  // (dataset, map) pairs held out
  PlacedSet val_set;                       // validation samples with their objects
  Batch val;                               // val_set encoded (symmetry 0)
  int unplaceable = 0;                     // samples with no room for the distractors
  int symmetries = 1;                      // symmetries drawn from (1: augmentation off)
};

// Splits the corpus's maps into training and validation by the settings'
// seed and drops unplaceable samples. Throws InputError if either side is
// left without samples or the split takes every map. `corpus` must outlive
// the result.
TrainData prepare_training(const TrainSettings& s, const Corpus& corpus);

// An uninitialised batch of `n` samples of the corpus's shape.
Batch make_batch(int64_t n, const Corpus& c, int window);

// Rows [from, to) of `b` (views, no copy).
Batch slice(const Batch& b, int64_t from, int64_t to);

// Every sample of `s` encoded as recorded (symmetry 0).
Batch encode_all(const Corpus& c, const PlacedSet& s, int window, InputAction input);

// The seed of epoch `epoch`'s distractors and symmetries.
uint64_t augment_seed(const TrainSettings& s, int epoch);

// Draws the next epoch's order of `samples` draw indices from `rng` into
// `order` (resized to `samples`: training samples × distractor_draws).
void shuffle_order(sim::Rng& rng, int64_t samples, std::vector<int64_t>* order);

// Fills rows 0..n-1 of `buf` with the training draws order[from..from+n):
// draw i is sample i % train_refs.size() (distractor_draws draws per sample
// and epoch), with distractors and a symmetry drawn from `aug_seed` and i.
// `scratch` holds planes_for(window) * cells floats.
void fill_train_batch(const Corpus& c, const TrainData& d, const TrainSettings& s,
                      const std::vector<int64_t>& order, int64_t from, int64_t n, uint64_t aug_seed,
                      Batch* buf, float* scratch);

}  // namespace tom::sps
