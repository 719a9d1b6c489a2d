// Flat parameter and gradient buffers, Adam on them (docs/design.md#dqn-update).
#include "m2as/torch_modules/flat_parameters.h"

#include <cmath>

namespace m2as::torch_modules {

FlatParameters::FlatParameters(std::vector<torch::Tensor> parameters, bool gradients)
    : parameters_(std::move(parameters)), gradients_(gradients) {
  int64_t n = 0;
  for (const auto& p : parameters_) {
    TORCH_CHECK(p.defined() && p.scalar_type() == torch::kFloat && p.device().is_cpu(),
                "FlatParameters: parameters must be float32 CPU tensors");
    offsets_.push_back(n);
    n += p.numel();
  }
  offsets_.push_back(n);
  flatten();
}

void FlatParameters::flatten() {
  torch::NoGradGuard no_grad;
  const int64_t n = offsets_.back();
  auto values = torch::empty({n});
  auto grads = gradients_ ? torch::zeros({n}) : torch::Tensor();
  for (size_t i = 0; i < parameters_.size(); ++i) {
    auto& p = parameters_[i];
    const int64_t k = p.numel();
    TORCH_CHECK(k == offsets_[i + 1] - offsets_[i], "FlatParameters: parameter ", i, " changed its size");
    auto value = values.narrow(0, offsets_[i], k).view(p.sizes());
    value.copy_(p.detach());
    if (gradients_) {
      auto grad = grads.narrow(0, offsets_[i], k).view(p.sizes());
      if (p.grad().defined()) grad.copy_(p.grad());
      p.mutable_grad() = grad;
    }
    p.set_data(value);
  }
  values_ = values;
  grads_ = grads;
}

bool FlatParameters::ensure() {
  if (parameters_.empty()) return false;
  const float* v = values_.data_ptr<float>();
  const float* g = gradients_ ? grads_.data_ptr<float>() : nullptr;
  for (size_t i = 0; i < parameters_.size(); ++i) {
    const auto& p = parameters_[i];
    const auto& grad = p.grad();
    const bool grad_moved =
        gradients_ && (!grad.defined() || grad.data_ptr() != g + offsets_[i] || !grad.is_contiguous());
    if (p.data_ptr() != v + offsets_[i] || !p.is_contiguous() || grad_moved) {
      flatten();
      return true;
    }
  }
  return false;
}

void adam_step(torch::Tensor& value, const torch::Tensor& grad, torch::Tensor& exp_avg, torch::Tensor& exp_avg_sq,
               int64_t step, double lr, double beta1, double beta2, double eps) {
  torch::NoGradGuard no_grad;
  const double bias_correction1 = 1 - std::pow(beta1, static_cast<double>(step));
  const double bias_correction2 = 1 - std::pow(beta2, static_cast<double>(step));
  exp_avg.mul_(beta1).add_(grad, 1 - beta1);
  exp_avg_sq.mul_(beta2).addcmul_(grad, grad, 1 - beta2);
  auto denom = (exp_avg_sq.sqrt() / std::sqrt(bias_correction2)).add_(eps);
  value.addcdiv_(exp_avg, denom, -lr / bias_correction1);
}

}  // namespace m2as::torch_modules
