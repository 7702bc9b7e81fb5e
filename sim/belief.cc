#include "sim/belief.h"

#include <cmath>

#include "sim/base/error.h"

namespace tom::sim {

Belief::Belief(const Map& map, int start) : p_(Eigen::VectorXd::Zero(map.cells())) {
  int n = 0;
  for (int c : map.free_cells())
    if (c != start) ++n;
  if (n == 0) throw InputError("belief: map has no free cell besides the start");
  for (int c : map.free_cells())
    if (c != start) p_[c] = 1.0 / n;
}

void Belief::observe(const FieldOfView& view, int position, int seen, double detection) {
  if (seen != kNothing) {
    // No false positives: only the seen cell keeps mass (likelihood d there).
    if (seen < 0 || seen >= p_.size() || p_[seen] <= 0.0 || !view.sees(position, seen))
      throw InputError("belief: observation of the target at cell " + std::to_string(seen) +
                       " has probability zero");
    p_.setZero();
    p_[seen] = 1.0;
    return;
  }
  // Not seen: every viewed cell keeps (1 - d) of its mass.
  const double miss = 1.0 - detection;
  for (int c : view.visible(position)) p_[c] *= miss;
  const double total = p_.sum();
  if (!(total > 0.0)) throw InputError("belief: 'nothing seen' has probability zero");
  p_ /= total;
}

double Belief::entropy() const {
  double h = 0.0;
  for (Eigen::Index i = 0; i < p_.size(); ++i)
    if (p_[i] > 0.0) h -= p_[i] * std::log2(p_[i]);
  return h;
}

int Belief::sample(Rng& rng) const {
  const double u = rng.uniform();
  double acc = 0.0;
  int last = -1;
  for (Eigen::Index i = 0; i < p_.size(); ++i) {
    if (p_[i] <= 0.0) continue;
    acc += p_[i];
    last = static_cast<int>(i);
    if (u < acc) return last;
  }
  return last;  // rounding left u above the total: the last supported cell
}

}  // namespace tom::sim
