// The intrinsic curiosity module (ICM; Pathak, Agrawal, Efros & Darrell, ICML 2017; docs/design.md#curiosity): a
// feature encoder φ, an inverse model predicting the action from (φ(o_t), φ(o_{t+1})) and a forward model predicting
// φ(o_{t+1}) from (φ(o_t), a_t). The forward model's error is the curiosity reward r_i = η · ½‖φ̂ − φ(o_{t+1})‖²; the
// loss (1 − β) L_I + β L_F trains all three. Here o is a robot's observation (its policy state, or the raw readings of
// what it last observed), the action one of the A candidates or NOP, and the robot's modality selects nothing but an
// input one-hot: one module serves every robot.
#pragma once

#include <torch/torch.h>

#include <vector>

namespace m2as::torch_modules {

/// Options of ICM. The defaults are Pathak et al.'s (their code's constants) where the setting carries over; the
/// sizes are scaled to this problem's small inputs. Example: `ICMOptions(56, 9, 3).feature_dim(32).beta(0.2)`.
struct ICMOptions {
  ICMOptions(int64_t input_dim, int64_t num_actions, int64_t num_heads)
      : input_dim_(input_dim), num_actions_(num_actions), num_heads_(num_heads) {}
  /// Size X of an observation o.
  TORCH_ARG(int64_t, input_dim);
  /// Number of actions A (the inverse model's classes).
  TORCH_ARG(int64_t, num_actions);
  /// Number of modalities M: the robot's modality enters the encoder as a one-hot (0: no one-hot).
  TORCH_ARG(int64_t, num_heads);
  /// Hidden sizes of the encoder X + M → … → feature_dim (ELU after every layer, the features' too, as the paper's
  /// convolutional encoder).
  TORCH_ARG(std::vector<int64_t>, encoder_hidden) = std::vector<int64_t>{128};
  /// Size F of φ (the paper: 288 for 42 × 42 frames; here the inputs have tens of values).
  TORCH_ARG(int64_t, feature_dim) = 32;
  /// Hidden sizes of the inverse model 2F → … → A (ReLU; the paper: one layer of 256).
  TORCH_ARG(std::vector<int64_t>, inverse_hidden) = std::vector<int64_t>{256};
  /// Hidden sizes of the forward model F + A → … → F (ReLU; the paper: one layer of 256).
  TORCH_ARG(std::vector<int64_t>, forward_hidden) = std::vector<int64_t>{256};
  /// β of the loss (1 − β) L_I + β L_F (the paper: 0.2).
  TORCH_ARG(double, beta) = 0.2;
  /// η of the reward η · ½‖φ̂ − φ‖² (the paper's PREDICTION_BETA: 0.01).
  TORCH_ARG(double, eta) = 0.01;
};

/// One pass of the ICM over B transitions: per-row terms, and the mean loss that trains it.
struct ICMLosses {
  torch::Tensor inverse;   ///< float [B]: −log p(a_t | φ(o_t), φ(o_{t+1})), the softmax over the valid actions
  torch::Tensor forward;   ///< float [B]: ½‖φ̂(φ(o_t), a_t) − φ(o_{t+1})‖² (summed over the F features)
  torch::Tensor total;     ///< scalar: (1 − β) mean(inverse) + β mean(forward)
  torch::Tensor features;  ///< float [B, F]: φ(o_t)
};

class ICMImpl : public torch::nn::Module {
 public:
  explicit ICMImpl(ICMOptions options);

  /// φ(o) [B, F] of observations o float [B, X] made by robots of modality `head` int64 [B].
  torch::Tensor features(const torch::Tensor& obs, const torch::Tensor& head);
  /// The inverse model's logits [B, A] with the invalid actions (mask bool [B, A] false) at −∞.
  torch::Tensor inverse_logits(const torch::Tensor& phi, const torch::Tensor& next_phi, const torch::Tensor& mask);
  /// The forward model's φ̂(o_{t+1}) [B, F] from φ(o_t) [B, F] and the action int64 [B].
  torch::Tensor predict(const torch::Tensor& phi, const torch::Tensor& action);
  /// The losses of transitions (o_t, head, a_t, o_{t+1}) with the valid actions `mask` of o_t (bool [B, A]; a_t must
  /// be one of them), with autograd.
  ICMLosses losses(const torch::Tensor& obs, const torch::Tensor& head, const torch::Tensor& action,
                   const torch::Tensor& next_obs, const torch::Tensor& mask);
  /// The curiosity reward η · ½‖φ̂ − φ(o_{t+1})‖² of each transition, float [B], without autograd.
  torch::Tensor intrinsic_reward(const torch::Tensor& obs, const torch::Tensor& head, const torch::Tensor& action,
                                 const torch::Tensor& next_obs);

  /// Redraws every parameter from LibTorch's default Linear initialisation with `gen`.
  void reset_parameters(at::Generator gen);
  const ICMOptions& options() const { return options_; }

 private:
  torch::Tensor encoder_input(const torch::Tensor& obs, const torch::Tensor& head) const;

  ICMOptions options_;
  torch::nn::ModuleList encoder_, inverse_, forward_;
};
TORCH_MODULE(ICM);

}  // namespace m2as::torch_modules
