// MLPs as ModuleLists of Linear layers (docs/design.md#m2vae, #dqn).
#include "m2as/torch_modules/mlp.h"

namespace m2as::torch_modules {

torch::nn::ModuleList make_mlp(int64_t in, const std::vector<int64_t>& hidden, int64_t out) {
  torch::nn::ModuleList layers;
  for (int64_t h : hidden) {
    layers->push_back(torch::nn::Linear(in, h));
    in = h;
  }
  if (out > 0) layers->push_back(torch::nn::Linear(in, out));
  return layers;
}

torch::Tensor mlp_forward(const torch::nn::ModuleList& layers, torch::Tensor x, bool activate_last) {
  const size_t n = layers->size();
  for (size_t i = 0; i < n; ++i) {
    x = layers->ptr(i)->as<torch::nn::Linear>()->forward(x);
    if (activate_last || i + 1 < n) x = torch::relu(x);
  }
  return x;
}

}  // namespace m2as::torch_modules
