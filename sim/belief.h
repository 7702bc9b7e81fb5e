// The actor's exact Bayesian belief over the target's cell (SPEC §2).
#pragma once

#include <Eigen/Core>

#include "sim/base/rng.h"
#include "sim/map.h"
#include "sim/view.h"

namespace tom::sim {

// Observation of one step: the cell where the target was seen, or kNothing.
constexpr int kNothing = -1;

// A probability over cells. Prior: uniform over free cells other than the
// start. Exact Bayes update b'(c) ∝ b(c)·P(obs | target at c) with detection
// probability d inside the view and no false positives. Value type; not
// thread-safe to mutate, safe to read concurrently.
class Belief {
 public:
  Belief(const Map& map, int start);

  // Applies the observation made standing at `position`. `seen` is the target
  // cell if it was detected, else kNothing. Throws InputError if the
  // observation has probability zero under the current belief.
  void observe(const FieldOfView& view, int position, int seen, double detection);

  const Eigen::VectorXd& probabilities() const { return p_; }
  double operator[](int cell) const { return p_[cell]; }
  // Shannon entropy in bits.
  double entropy() const;
  // Draws a cell from the belief (inverse CDF over cells).
  int sample(Rng& rng) const;

 private:
  Eigen::VectorXd p_;
};

}  // namespace tom::sim
