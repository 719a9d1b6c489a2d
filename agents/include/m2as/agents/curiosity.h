// Curiosity as a reward (docs/design.md#curiosity): the ICM (torch_modules/icm.h) with its own Adam, trained on the
// replay's curiosity windows, and the intrinsic return it adds to a sampled batch's rewards, recomputed at sampling
// time because the model keeps learning (the stored rewards stay the environment's). The reward is normalised by a
// running standard deviation of the raw rewards (Burda et al., ICLR 2019: without it the scale drifts as the model
// learns), so that η sets its scale against the environment's.
#pragma once

#include <torch/torch.h>

#include <functional>

#include "m2as/agents/replay.h"
#include "m2as/agents/transitions.h"
#include "m2as/torch_modules/icm.h"

namespace m2as::agents {

/// Running count, mean and variance of a stream of values (Chan et al.'s parallel update, in double).
class RunningMoments {
 public:
  void add(const torch::Tensor& values);
  int64_t count() const { return count_; }
  double mean() const { return mean_; }
  /// The population variance (0 before two values).
  double variance() const { return count_ > 1 ? m2_ / static_cast<double>(count_) : 0.0; }
  /// [count, mean, M2] as a double tensor, and back.
  torch::Tensor state() const;
  void set_state(const torch::Tensor& state);

 private:
  int64_t count_ = 0;
  double mean_ = 0, m2_ = 0;
};

/// Options of Curiosity. Example: `CuriosityOptions(ICMOptions(56, 9, 3).eta(0.3)).batch_size(64)`.
struct CuriosityOptions {
  /* implicit */ CuriosityOptions(torch_modules::ICMOptions icm) : icm_(std::move(icm)) {}
  TORCH_ARG(torch_modules::ICMOptions, icm);
  /// Adam's learning rate (the paper: 1e-3).
  TORCH_ARG(double, lr) = 1e-3;
  /// Rows per ICM update, drawn uniformly from the replay with the module's own generator (every step of their
  /// windows trains it).
  TORCH_ARG(int64_t, batch_size) = 64;
  /// ICM updates per DQN update.
  TORCH_ARG(int64_t, updates_per_update) = 1;
  /// Use η · r_i / σ(r_i), σ the running standard deviation of the raw rewards r_i = η · ½‖φ̂ − φ‖²: a reward whose
  /// standard deviation is η whatever the features' scale; false: r_i as the paper.
  TORCH_ARG(bool, normalize) = true;
  /// Maximal global L2 norm of the ICM's gradient (the paper's A3C: 40); <= 0 switches clipping off.
  TORCH_ARG(double, grad_clip_norm) = 40.0;
  /// Seeds the ICM's initialisation and its batches.
  TORCH_ARG(uint64_t, seed) = 0;
};

/// What one ICM update did (its losses are means over the batch's steps).
struct CuriosityUpdate {
  double loss = 0, inverse_loss = 0, forward_loss = 0, grad_norm = 0;
};

class Curiosity {
 public:
  explicit Curiosity(CuriosityOptions options);

  /// The raw curiosity rewards η · ½‖φ̂ − φ‖² of every step of the batch's windows, float [B, n] (0 after a row's
  /// m steps), without autograd and without touching the running moments. m2as::Error for a batch without windows.
  torch::Tensor step_rewards(const Transitions& batch);
  /// The intrinsic m-step return of every row, Σ_{j<m} γ^j r̃_j [B], r̃ = reward_scale() · r_i (normalize: the moments
  /// first take this batch's rewards). What the DQN's batch gains.
  torch::Tensor intrinsic_returns(const Transitions& batch, double gamma);
  /// One gradient step on (1 − β) L_I + β L_F over every step of the batch's windows. m2as::Error without any change
  /// when the loss or the gradient norm is not finite.
  CuriosityUpdate update(const Transitions& batch);
  /// updates_per_update() updates on batches of batch_size() rows drawn uniformly from `replay`; the mean of them.
  CuriosityUpdate train_step(const ReplayBuffer& replay);

  /// The factor from raw to used rewards: η / σ(r_i) with normalize (1 before two rewards), else 1.
  double reward_scale() const;
  /// Called on the ICM's gradients after backward, before clipping and Adam (data-parallel training averages them).
  using GradientHook = std::function<void(const std::vector<torch::Tensor>& gradients)>;
  void set_gradient_hook(GradientHook hook) { gradient_hook_ = std::move(hook); }

  torch_modules::ICM module() const { return icm_; }
  const RunningMoments& moments() const { return moments_; }
  /// Sets the running moments from RunningMoments::state() (a distributed rank's own).
  void set_moments(const torch::Tensor& state) { moments_.set_state(state); }
  int64_t updates() const { return updates_; }
  at::Generator generator() const { return gen_; }
  const CuriosityOptions& options() const { return options_; }

  /// The ICM, Adam's state, the moments, the update count and the generator; load() refuses (m2as::Error naming
  /// both) an archive of other sizes.
  void save(torch::serialize::OutputArchive& archive) const;
  void load(torch::serialize::InputArchive& archive);

 private:
  /// The valid steps of the batch's windows as rows: (o_j, head, a_j, o_{j+1}, mask_j) and where they came from.
  struct Steps {
    torch::Tensor obs, head, action, next_obs, mask, index;  // index: row · n + j
  };
  Steps valid_steps(const Transitions& batch) const;
  /// The raw rewards of those steps, float [S].
  torch::Tensor valid_rewards(const Steps& steps);
  /// Per-step values [S] put back in the batch's windows, float [B, n] (0 after a row's m steps).
  static torch::Tensor on_windows(const Transitions& batch, const Steps& steps, const torch::Tensor& values);

  CuriosityOptions options_;
  torch_modules::ICM icm_;
  std::unique_ptr<torch::optim::Adam> optimizer_;
  at::Generator gen_;
  RunningMoments moments_;
  int64_t updates_ = 0;
  GradientHook gradient_hook_;
};

}  // namespace m2as::agents
