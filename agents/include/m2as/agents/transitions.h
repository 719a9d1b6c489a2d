// A batch of transitions of the perceived environment (docs/design.md#perceived-environment, #dqn) as a structure of
// arrays: what robots hand to the replay buffer, what the replay hands to the DQN update.
#pragma once

#include <torch/torch.h>

#include <vector>

namespace m2as::agents {

/// B transitions (s, m, a, R, s', mask', done, γ^n), one tensor per field, rows aligned.
struct Transitions {
  torch::Tensor state;       ///< float [B, S]: policy state of the acting robot
  torch::Tensor head;        ///< int64 [B]: its modality (the DQN head)
  torch::Tensor action;      ///< int64 [B]: the action taken, in [0, A)
  torch::Tensor reward;      ///< float [B]: the (n-step) return R = Σ_k γ^k r_k
  torch::Tensor next_state;  ///< float [B, S]: the state n steps later
  torch::Tensor next_mask;   ///< bool [B, A]: valid actions in next_state
  torch::Tensor done;        ///< float [B] (0 / 1; bool accepted): the episode ended within the n steps
  /// float [B]: the bootstrap discount γ^n (n = steps actually summed). Undefined means γ of
  /// a 1-step transition (ReplayOptions::gamma or DQNAgentOptions::gamma).
  torch::Tensor discount = {};
  /// float [B, A]: every action's expected immediate reward in `state` (the chosen one's is
  /// `reward` for 1-step transitions), for the reward head (docs/design.md#reward-head); undefined
  /// when not recorded.
  torch::Tensor candidate_reward = {};
  /// bool [B, A]: the actions of `state` that candidate_reward holds (the valid ones).
  torch::Tensor candidate_valid = {};
  /// The row's window for the curiosity module (docs/design.md#curiosity), undefined without one: the observations
  /// o_t … o_{t+m} of the m steps the row sums (float [B, n + 1, X], zeros after o_{t+m}), their actions (int64
  /// [B, n], −1 after the m-th) and the valid actions at each (bool [B, n, A]). A 1-step transition has n = 1.
  torch::Tensor curiosity_obs = {}, curiosity_action = {}, curiosity_mask = {};

  /// Number of rows (0 for an empty, undefined batch).
  int64_t size() const { return state.defined() ? state.size(0) : 0; }
  /// Rows `index` (int64 [k]) of every field.
  Transitions index_select(const torch::Tensor& index) const;
};

/// Concatenates batches row-wise, skipping empty ones (all empty gives an empty batch).
Transitions cat(const std::vector<Transitions>& parts);

}  // namespace m2as::agents
