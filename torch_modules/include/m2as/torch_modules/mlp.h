// The multilayer perceptrons of the M²VAE and the multi-headed DQN (docs/design.md#m2vae, #dqn):
// Linear layers in a ModuleList with ReLU between them.
#pragma once

#include <torch/torch.h>

#include <vector>

namespace m2as::torch_modules {

/// Linear layers in → hidden… (→ out when out > 0), LibTorch's default initialisation.
torch::nn::ModuleList make_mlp(int64_t in, const std::vector<int64_t>& hidden, int64_t out);

/// Applies an MLP stored as a ModuleList of Linear layers: ReLU after every layer, or after
/// all but the last when `activate_last` is false.
torch::Tensor mlp_forward(const torch::nn::ModuleList& layers, torch::Tensor x, bool activate_last);

}  // namespace m2as::torch_modules
