// What the DQN's autograd update and the curiosity module's share after backward (docs/design.md#dqn-targets,
// #curiosity): the data-parallel hook on every parameter's gradient, then clipping to a global norm.
#pragma once

#include <torch/torch.h>

#include <functional>
#include <vector>

namespace m2as::agents {

/// Hands every gradient of `params` to `hook` (undefined ones created as zeros), then clips their global L2 norm at
/// `clip_norm` (<= 0: no clipping); returns the norm before clipping.
inline double hooked_clipped_norm(const std::vector<torch::Tensor>& params,
                                  const std::function<void(const std::vector<torch::Tensor>&)>& hook,
                                  double clip_norm) {
  if (hook) {
    std::vector<torch::Tensor> grads;
    for (auto p : params) {
      if (!p.grad().defined()) p.mutable_grad() = torch::zeros_like(p);
      grads.push_back(p.grad());
    }
    hook(grads);
  }
  if (clip_norm > 0) return torch::nn::utils::clip_grad_norm_(params, clip_norm);
  std::vector<torch::Tensor> norms;
  for (const auto& p : params)
    if (p.grad().defined()) norms.push_back(p.grad().norm());
  return torch::stack(norms).norm().item<double>();
}

}  // namespace m2as::agents
