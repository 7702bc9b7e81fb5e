// Loss of one batch (SPEC §5) and one optimiser step. Private header (torch).
#pragma once

#include <vector>

#include <torch/torch.h>

#include "sps/api.h"
#include "sps/net.h"

namespace tom::sps {

// One batch of encoded samples.
struct Batch {
  torch::Tensor x;            // [B, 20, H, W] float
  torch::Tensor target;       // [B] int64 cell
  torch::Tensor action;       // [B] int64 a_t
  torch::Tensor position;     // [B] int64 p_{t+1}
  torch::Tensor belief;       // [B, cells] float b_t (zeros where unknown)
  torch::Tensor belief_mask;  // [B] float, 1 where the belief is known
};

// The weight tensors the L1/L2 penalties act on: every parameter whose name
// ends in "weight" (conv, linear and batch-norm scales, as in the PyTorch
// reference); biases are not penalised. Without `action_head`, the action
// head's weights are left out (TrainSettings::reg_action_head).
std::vector<torch::Tensor> penalised_weights(SpsNet& net, bool action_head = true);

// Loss terms as tensors; `total` is what backward() runs on.
struct LossTerms {
  torch::Tensor target, action, position, belief, l1, l2, total;
};

// Cross-entropy for target, action and next position; the belief head's
// KL(b_t || softmax(logits)) averaged over the batch samples whose belief is
// known (zero if none, so other-agent data train no belief head); plus the
// weighted L1/L2 penalties under `reduction`. Heads weigh equally.
// `total` includes the penalties. With `penalty_in_graph` false the
// penalties are computed without autograd (for reporting) and `total` holds
// only the heads' terms: the caller then adds their exact gradient with
// add_penalty_grad() after backward(), the same gradient at a fraction of
// autograd's cost (docs/performance.md).
LossTerms compute_loss(const SpsOutput& out, const Batch& batch,
                       const std::vector<torch::Tensor>& weights, double l1, double l2,
                       RegReduction reduction, bool penalty_in_graph = true);

// Adds d(l1·L1 + l2·L2)/dw to every weight's grad under `reduction`:
// l1·sign(w)/n + 2·l2·w/n with n = 1 (sum), the count of all weights (mean)
// or the layer's size (layer-mean). Call after backward().
void add_penalty_grad(const std::vector<torch::Tensor>& weights, double l1, double l2,
                      RegReduction reduction);

// Per-sample KL(p || softmax(logits)) in nats: [B].
torch::Tensor belief_kl(const torch::Tensor& logits, const torch::Tensor& p);

}  // namespace tom::sps
