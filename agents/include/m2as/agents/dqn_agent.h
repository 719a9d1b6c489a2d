// The DQN meta-agent of docs/design.md#dqn-targets on the M-headed network: ε-greedy acting under action masks,
// Double-DQN targets (van Hasselt et al., AAAI 2016) with masked bootstrap, Huber loss weighted
// by importance weights, Adam, gradient-norm clipping and a target network (hard copy every C
// updates or Polyak averaging).
#pragma once

#include <torch/torch.h>

#include <functional>

#include "m2as/agents/policy.h"
#include "m2as/agents/replay.h"
#include "m2as/agents/transitions.h"
#include "m2as/core/enum_names.h"
#include "m2as/torch_modules/flat_parameters.h"
#include "m2as/torch_modules/multi_head_dqn.h"

namespace m2as::agents {

enum class EpsilonDecay {
  /// ε(t) = start + (end − start) · min(t, steps) / steps.
  kLinear,
  /// ε(t) = start · (end / start)^(min(t, steps) / steps): geometric, end reached at `steps`.
  kExponential,
};

/// The exploration schedule. Example: `EpsilonSchedule().start(1.0).end(0.01).steps(20000)`.
struct EpsilonSchedule {
  /// ε after t decisions.
  double value(int64_t t) const;

  /// ε at step 0.
  TORCH_ARG(double, start) = 1.0;
  /// ε from `steps` on.
  TORCH_ARG(double, end) = 0.01;
  /// Number of decisions (acted rows) over which ε goes from start to end.
  TORCH_ARG(int64_t, steps) = 10000;
  TORCH_ARG(EpsilonDecay, decay) = EpsilonDecay::kLinear;
};

enum class TargetUpdate {
  /// θ⁻ ← θ after every `target_update_every` updates.
  kHard,
  /// θ⁻ ← (1 − τ) θ⁻ + τ θ after every update.
  kPolyak,
};

/// Options of DQNAgent. Example (docs/design.md#benchmarks):
/// `DQNAgentOptions(MultiHeadDQNOptions(12, 5, 3)).gamma(0.95).lr(1e-3).batch_size(64)`.
struct DQNAgentOptions {
  /* implicit */ DQNAgentOptions(torch_modules::MultiHeadDQNOptions network) : network_(std::move(network)) {}
  /// The online (and target) network.
  TORCH_ARG(torch_modules::MultiHeadDQNOptions, network);
  /// Discount γ of transitions that carry no discount of their own.
  TORCH_ARG(double, gamma) = 0.95;
  /// Adam learning rate.
  TORCH_ARG(double, lr) = 1e-3;
  /// Batch size of train_step.
  TORCH_ARG(int64_t, batch_size) = 64;
  /// Double DQN: a* = argmax_valid Q_online(s'), bootstrap Q_target(s', a*); else max_valid Q_target.
  TORCH_ARG(bool, double_dqn) = true;
  TORCH_ARG(TargetUpdate, target_update) = TargetUpdate::kHard;
  /// C of the hard target update.
  TORCH_ARG(int64_t, target_update_every) = 1000;
  /// τ of the Polyak target update.
  TORCH_ARG(double, tau) = 0.005;
  /// δ of the Huber loss (quadratic below, linear above).
  TORCH_ARG(double, huber_delta) = 1.0;
  /// Maximal global L2 norm of the gradient; <= 0 switches clipping off.
  TORCH_ARG(double, grad_clip_norm) = 10.0;
  TORCH_ARG(EpsilonSchedule, epsilon) = EpsilonSchedule();
  /// The update of docs/design.md#dqn-update: the batch sorted by head, the gradient by the chain
  /// rule written out (MultiHeadDQN::backward_sorted) and Adam, clipping and target updates on
  /// flat buffers (FlatParameters): 1.7–2.2× faster (BM_DQNUpdate) than autograd with torch::optim::Adam, which
  /// `false` selects (the reference it is tested against; the values agree up to float rounding).
  /// Checkpoints are the same either way. The equivariant network has no written-out backward:
  /// it always updates with autograd.
  TORCH_ARG(bool, fused_update) = true;
  /// Weight w of the reward head's loss (network().reward_head(); docs/design.md#reward-head):
  /// L = Huber(R̂.detach + Ĉ − y) on the taken action + w · mean over the valid actions of
  /// Huber(R̂ − r̄), r̄ the batch's candidate_reward. The TD term does not move R̂.
  TORCH_ARG(double, reward_head_weight) = 1.0;
  /// K > 0: value decomposition (VDN, Sunehag et al., AAMAS 2018; docs/design.md#vdn). The batches are team rows
  /// (join_team: K robots' states side by side, head and action encode_team'd) trained on Q_team = Σ_k Q(s_k, a_k)
  /// against y = R + γ^n Σ_k max Q⁻(s'_k) with the team's reward; acting stays per robot. 0: per-robot DQN.
  TORCH_ARG(int64_t, vdn_robots) = 0;
  /// Seeds the network initialisation, exploration and replay sampling.
  TORCH_ARG(uint64_t, seed) = 0;
};

/// What one update did. `td_errors` (float [B], y − Q(s, a), detached) feed update_priorities.
struct DQNUpdate {
  double loss = 0;
  double mean_abs_td = 0;
  double mean_q = 0;
  double grad_norm = 0;    ///< before clipping
  double reward_loss = 0;  ///< the reward head's term (before its weight); 0 without the head
  torch::Tensor td_errors;
};

class DQNAgent {
 public:
  explicit DQNAgent(DQNAgentOptions options);

  /// ε-greedy actions int64 [B] with the given ε: each row explores with probability ε,
  /// uniformly over its valid actions, and otherwise takes the greedy valid action. Invalid
  /// actions are never returned (m2as::Error for a row without a valid action).
  torch::Tensor act(const PolicyInput& input, double epsilon);
  /// ε-greedy with ε = epsilon() of the schedule; advances decisions() by B.
  torch::Tensor act(const PolicyInput& input);
  /// Greedy valid actions (ε = 0).
  torch::Tensor greedy(const PolicyInput& input);

  /// The bootstrap targets y = R + γ^n (1 − done) Q_target(s', a*) [B] (no autograd), with
  /// a* = argmax over the valid actions of s' of Q_online (Double DQN) or of Q_target; a next
  /// state without valid actions counts as terminal. VDN: the sum of that over the team row's robots.
  torch::Tensor targets(const Transitions& batch);

  /// One gradient step on the Huber loss of Q_online(s, a) − y, weighted by `weights` [B]
  /// (undefined = 1), with gradient clipping and the target update. m2as::Error without any
  /// change to the networks or the optimiser when the loss or the gradient norm is not finite.
  DQNUpdate update(const Transitions& batch, const torch::Tensor& weights = {});
  /// Samples batch_size() transitions with the agent's generator, updates, and feeds the TD
  /// errors back to a prioritised replay.
  DQNUpdate train_step(ReplayBuffer& replay);
  /// The same with the sampled batch handed to `reshape` before the update, e.g. to add the curiosity module's
  /// intrinsic returns to its rewards (docs/design.md#curiosity); the replay keeps what was stored.
  using BatchHook = std::function<void(Transitions& batch)>;
  DQNUpdate train_step(ReplayBuffer& replay, const BatchHook& reshape);

  /// θ⁻ ← θ.
  void sync_target();

  /// ε of the schedule at decisions().
  double epsilon() const { return options_.epsilon().value(decisions_); }
  /// Rows acted on by act(input) (the schedule's clock).
  int64_t decisions() const { return decisions_; }
  /// Sets the schedule's clock, e.g. to the decisions of every process of a data-parallel run.
  void set_decisions(int64_t decisions) { decisions_ = decisions; }

  /// Called on the gradients of every update after backward, before clipping and Adam's step:
  /// data-parallel training averages them over the processes there (docs/design.md#distributed).
  /// Every gradient is defined then (zeros for heads the batch did not use); the fused update
  /// hands its one flat gradient buffer.
  using GradientHook = std::function<void(const std::vector<torch::Tensor>& gradients)>;
  void set_gradient_hook(GradientHook hook) { gradient_hook_ = std::move(hook); }
  /// Gradient steps taken.
  int64_t updates() const { return updates_; }

  torch_modules::MultiHeadDQN online() const { return online_; }
  torch_modules::MultiHeadDQN target() const { return target_; }
  /// The Adam optimiser. With fused_update its states are views of the agent's flat moment
  /// buffers: restore them with load(), not by loading the optimiser itself.
  torch::optim::Adam& optimizer() { return *optimizer_; }
  at::Generator generator() const { return gen_; }
  const DQNAgentOptions& options() const { return options_; }

  /// Everything needed to continue exactly: architecture, online and target networks, Adam
  /// state, counters and the generator state. load() refuses (m2as::Error naming the sizes) an
  /// archive of another architecture. The replay saves itself (ReplayBuffer::save); a checkpoint
  /// holds both as sub-archives, e.g. `out.write("agent", a); out.write("replay", r)`.
  void save(torch::serialize::OutputArchive& archive) const;
  void load(torch::serialize::InputArchive& archive);

 private:
  DQNUpdate update_autograd(const Transitions& batch, const torch::Tensor& weights);
  /// VDN: the team rows' Q_team(s, a) = Σ_k Q_online(s_k, a_k) (with autograd) and targets y [B].
  torch::Tensor team_q(const Transitions& batch);
  torch::Tensor team_targets(const Transitions& batch);
  DQNUpdate update_fused(const Transitions& batch, const torch::Tensor& weights);
  void finish_update();
  /// y of targets() from the next-state Q-values of the target network and, for Double DQN, of
  /// the online one (undefined otherwise).
  torch::Tensor bootstrap_targets(const Transitions& b, const torch::Tensor& q_target,
                                  const torch::Tensor& q_online) const;
  /// Fused update: points Adam's state at the flat moment buffers (after construction and load()).
  void adopt_optimizer_state();

  DQNAgentOptions options_;
  bool fused_ = false;  // fused_update() for a network that has the written-out backward
  torch_modules::MultiHeadDQN online_;
  torch_modules::MultiHeadDQN target_;
  std::unique_ptr<torch::optim::Adam> optimizer_;
  at::Generator gen_;
  int64_t decisions_ = 0;
  int64_t updates_ = 0;
  GradientHook gradient_hook_;
  // Fused update only: flat parameters of both networks and Adam's moments over the online one.
  torch_modules::FlatParameters online_flat_, target_flat_;
  torch::Tensor exp_avg_, exp_avg_sq_;
  std::vector<torch::optim::AdamParamState*> adam_states_;  // owned by optimizer_, one per parameter
};

/// The agent while it learns, as a Policy for the rollout: ε-greedy with the agent's schedule
/// (DQNAgent::act, which advances it). It reads only the PolicyInput.
class ExploringPolicy : public Policy {
 public:
  explicit ExploringPolicy(DQNAgent& agent) : agent_(agent) {}
  torch::Tensor act(const Decision& decision) override { return agent_.act(decision.input); }
  std::string name() const override { return "dqn-exploring"; }

 private:
  DQNAgent& agent_;
};

}  // namespace m2as::agents

namespace m2as {
/// linear, exponential.
template <>
const EnumNames<agents::EpsilonDecay>& enum_names<agents::EpsilonDecay>();
/// hard, polyak.
template <>
const EnumNames<agents::TargetUpdate>& enum_names<agents::TargetUpdate>();
}  // namespace m2as
