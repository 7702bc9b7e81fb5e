#include "sps/loss.h"

#include <optional>
#include <string>

namespace tom::sps {

std::vector<torch::Tensor> penalised_weights(SpsNet& net, bool action_head) {
  std::vector<torch::Tensor> w;
  for (const auto& item : net->named_parameters()) {
    const std::string& name = item.key();
    if (!action_head && name.rfind("action.", 0) == 0) continue;
    const std::string suffix = "weight";
    if (name.size() >= suffix.size() &&
        name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0) {
      w.push_back(item.value());
    }
  }
  return w;
}

torch::Tensor belief_kl(const torch::Tensor& logits, const torch::Tensor& p) {
  const torch::Tensor log_q = torch::log_softmax(logits, 1);
  // xlogy gives 0·log 0 = 0 for the cells the actor has ruled out.
  return (torch::xlogy(p, p) - p * log_q).sum(1);
}

namespace {

int64_t total_numel(const std::vector<torch::Tensor>& weights) {
  int64_t n = 0;
  for (const torch::Tensor& w : weights) n += w.numel();
  return n;
}

}  // namespace

void add_penalty_grad(const std::vector<torch::Tensor>& weights, double l1, double l2,
                      RegReduction reduction) {
  if (l1 <= 0 && l2 <= 0) return;
  torch::NoGradGuard no_grad;
  const double all = static_cast<double>(total_numel(weights));
  for (const torch::Tensor& w : weights) {
    const double n = reduction == RegReduction::kSum    ? 1.0
                     : reduction == RegReduction::kMean ? all
                                                        : static_cast<double>(w.numel());
    if (!w.grad().defined()) w.mutable_grad() = torch::zeros_like(w);
    torch::Tensor g = w.mutable_grad();
    if (l1 > 0) g.add_(w.sign(), l1 / n);
    if (l2 > 0) g.add_(w, 2.0 * l2 / n);
  }
}

LossTerms compute_loss(const SpsOutput& out, const Batch& batch,
                       const std::vector<torch::Tensor>& weights, double l1, double l2,
                       RegReduction reduction, bool penalty_in_graph) {
  namespace F = torch::nn::functional;
  LossTerms t;
  t.target = F::cross_entropy(out.target, batch.target);
  t.action = F::cross_entropy(out.action, batch.action);
  t.position = F::cross_entropy(out.position, batch.position);
  if (out.belief.defined()) {
    const torch::Tensor known = batch.belief_mask.sum();
    t.belief =
        (belief_kl(out.belief, batch.belief) * batch.belief_mask).sum() / known.clamp_min(1.0);
  } else {
    t.belief = torch::zeros({}, out.target.options());
  }
  torch::Tensor abs_sum = torch::zeros({}, out.target.options());
  torch::Tensor sq_sum = torch::zeros({}, out.target.options());
  if (l1 > 0 || l2 > 0) {
    std::optional<torch::NoGradGuard> no_grad;
    if (!penalty_in_graph) no_grad.emplace();
    int64_t count = 0;
    for (const torch::Tensor& w : weights) {
      if (reduction == RegReduction::kLayerMean) {
        if (l1 > 0) abs_sum = abs_sum + w.abs().mean();
        if (l2 > 0) sq_sum = sq_sum + w.square().mean();
      } else {
        if (l1 > 0) abs_sum = abs_sum + w.abs().sum();
        if (l2 > 0) sq_sum = sq_sum + w.square().sum();
      }
      count += w.numel();
    }
    if (reduction == RegReduction::kMean && count > 0) {
      abs_sum = abs_sum / static_cast<double>(count);
      sq_sum = sq_sum / static_cast<double>(count);
    }
  }
  t.l1 = abs_sum * l1;
  t.l2 = sq_sum * l2;
  t.total = t.target + t.action + t.position + t.belief;
  if (penalty_in_graph) t.total = t.total + t.l1 + t.l2;
  return t;
}

}  // namespace tom::sps
