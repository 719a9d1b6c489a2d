// One contiguous buffer for all parameters of a network and one for their gradients
// (docs/design.md#dqn-update): the parameters become views of the buffers, so that the gradient
// norm, clipping, Adam and target copies are a few operations on two buffers instead of a loop
// over every tensor.
#pragma once

#include <torch/torch.h>

#include <vector>

namespace m2as::torch_modules {

class FlatParameters {
 public:
  FlatParameters() = default;
  /// Moves the values of `parameters` into one float buffer and, with `gradients`, their
  /// gradients (zero where undefined) into another; every parameter keeps its identity
  /// (Tensor::set_data), so modules and optimisers that hold it see the change. All must be
  /// float32 CPU tensors.
  explicit FlatParameters(std::vector<torch::Tensor> parameters, bool gradients = true);

  /// Re-flattens when a parameter or its gradient no longer lies in the buffers, keeping their
  /// current values: Module::load() replaces a parameter's storage, zero_grad(true) drops a
  /// gradient. Returns whether it did. Cheap (pointer comparisons) when nothing moved.
  bool ensure();

  /// The buffers, float [N] with N the number of scalars of all parameters (grads() undefined
  /// without gradients).
  const torch::Tensor& values() const { return values_; }
  const torch::Tensor& grads() const { return grads_; }
  /// The parameters, in the order given.
  const std::vector<torch::Tensor>& parameters() const { return parameters_; }
  /// Where parameter i starts in the buffers.
  int64_t offset(size_t i) const { return offsets_[i]; }
  bool empty() const { return parameters_.empty(); }

 private:
  void flatten();
  std::vector<torch::Tensor> parameters_;
  std::vector<int64_t> offsets_;
  bool gradients_ = true;
  torch::Tensor values_, grads_;
};

/// Adam (Kingma & Ba, ICLR 2015) on flat buffers, the same arithmetic as torch::optim::Adam
/// without weight decay or AMSGrad: m ← β₁m + (1−β₁)g, v ← β₂v + (1−β₂)g², θ ← θ − lr/(1−β₁ᵗ) ·
/// m / (√v / √(1−β₂ᵗ) + ε), with t the step after incrementing.
void adam_step(torch::Tensor& value, const torch::Tensor& grad, torch::Tensor& exp_avg, torch::Tensor& exp_avg_sq,
               int64_t step, double lr, double beta1, double beta2, double eps);

}  // namespace m2as::torch_modules
