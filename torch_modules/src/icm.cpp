// The ICM of docs/design.md#curiosity (Pathak et al. 2017): encoder, inverse and forward models, losses, reward.
#include "m2as/torch_modules/icm.h"

#include <cmath>
#include <limits>

#include "m2as/torch_modules/mlp.h"

namespace m2as::torch_modules {

ICMImpl::ICMImpl(ICMOptions options) : options_(std::move(options)) {
  const auto& o = options_;
  TORCH_CHECK(o.input_dim() > 0 && o.num_actions() > 0 && o.num_heads() >= 0 && o.feature_dim() > 0,
              "ICM: input_dim, num_actions and feature_dim must be positive, num_heads >= 0");
  TORCH_CHECK(o.beta() >= 0 && o.beta() <= 1, "ICM: beta must be in [0, 1], got ", o.beta());
  TORCH_CHECK(o.eta() > 0, "ICM: eta must be positive, got ", o.eta());
  encoder_ = register_module("encoder", make_mlp(o.input_dim() + o.num_heads(), o.encoder_hidden(), o.feature_dim()));
  inverse_ = register_module("inverse", make_mlp(2 * o.feature_dim(), o.inverse_hidden(), o.num_actions()));
  forward_ =
      register_module("forward", make_mlp(o.feature_dim() + o.num_actions(), o.forward_hidden(), o.feature_dim()));
}

torch::Tensor ICMImpl::encoder_input(const torch::Tensor& obs, const torch::Tensor& head) const {
  TORCH_CHECK(obs.dim() == 2 && obs.size(1) == options_.input_dim(), "ICM: observations must be [B, ",
              options_.input_dim(), "], got ", obs.sizes());
  if (options_.num_heads() == 0) return obs;
  TORCH_CHECK(head.dim() == 1 && head.size(0) == obs.size(0), "ICM: one head per observation");
  return torch::cat({obs, torch::one_hot(head, options_.num_heads()).to(obs.scalar_type())}, 1);
}

torch::Tensor ICMImpl::features(const torch::Tensor& obs, const torch::Tensor& head) {
  auto x = encoder_input(obs, head);
  for (size_t i = 0; i < encoder_->size(); ++i) x = torch::elu(encoder_->ptr(i)->as<torch::nn::Linear>()->forward(x));
  return x;
}

torch::Tensor ICMImpl::inverse_logits(const torch::Tensor& phi, const torch::Tensor& next_phi,
                                      const torch::Tensor& mask) {
  auto logits = mlp_forward(inverse_, torch::cat({phi, next_phi}, 1), /*activate_last=*/false);
  return logits.masked_fill(mask.logical_not(), -std::numeric_limits<float>::infinity());
}

torch::Tensor ICMImpl::predict(const torch::Tensor& phi, const torch::Tensor& action) {
  auto a = torch::one_hot(action, options_.num_actions()).to(phi.scalar_type());
  return mlp_forward(forward_, torch::cat({phi, a}, 1), /*activate_last=*/false);
}

ICMLosses ICMImpl::losses(const torch::Tensor& obs, const torch::Tensor& head, const torch::Tensor& action,
                          const torch::Tensor& next_obs, const torch::Tensor& mask) {
  TORCH_CHECK(mask.dim() == 2 && mask.size(0) == obs.size(0) && mask.size(1) == options_.num_actions() &&
                  mask.scalar_type() == torch::kBool,
              "ICM: the valid actions must be bool [B, ", options_.num_actions(), "]");
  TORCH_CHECK(mask.gather(1, action.unsqueeze(1)).all().item<bool>(), "ICM: an action is not among its valid ones");
  ICMLosses out;
  const auto both = features(torch::cat({obs, next_obs}, 0), torch::cat({head, head}, 0));
  const int64_t B = obs.size(0);
  out.features = both.narrow(0, 0, B);
  const auto next_phi = both.narrow(0, B, B);
  // Cross-entropy over the valid actions only: log_softmax of −∞ logits is −∞, their probability exactly 0.
  const auto log_p = torch::log_softmax(inverse_logits(out.features, next_phi, mask), 1);
  out.inverse = -log_p.gather(1, action.unsqueeze(1)).squeeze(1);
  // As the paper's code: φ(o_{t+1}) is not stopped, both terms train the encoder.
  out.forward = 0.5 * (predict(out.features, action) - next_phi).pow(2).sum(1);
  out.total = (1 - options_.beta()) * out.inverse.mean() + options_.beta() * out.forward.mean();
  return out;
}

torch::Tensor ICMImpl::intrinsic_reward(const torch::Tensor& obs, const torch::Tensor& head,
                                        const torch::Tensor& action, const torch::Tensor& next_obs) {
  torch::NoGradGuard no_grad;
  const auto phi = features(obs, head), next_phi = features(next_obs, head);
  return options_.eta() * 0.5 * (predict(phi, action) - next_phi).pow(2).sum(1);
}

void ICMImpl::reset_parameters(at::Generator gen) {
  torch::NoGradGuard no_grad;
  for (const auto* layers : {&encoder_, &inverse_, &forward_})
    for (size_t i = 0; i < (*layers)->size(); ++i) {
      auto linear = (*layers)->ptr(i)->as<torch::nn::Linear>();
      const double bound = 1.0 / std::sqrt(static_cast<double>(linear->weight.size(1)));
      linear->weight.uniform_(-bound, bound, gen);
      linear->bias.uniform_(-bound, bound, gen);
    }
}

}  // namespace m2as::torch_modules
