// Experience replay of docs/design.md#replay in preallocated tensors (structure of arrays, a ring index and a
// size): uniform sampling, or prioritised replay (Schaul et al., ICLR 2016) with a sum tree,
// priorities (|δ| + ε)^α, stratified sampling and importance weights (N·P(i))^−β / max_j w_j
// with β annealed linearly. n-step returns are formed before storing (n_step.h).
#pragma once

#include <torch/torch.h>

#include <memory>

#include "m2as/agents/sum_tree.h"
#include "m2as/agents/transitions.h"

namespace m2as::agents {

/// Options of ReplayBuffer. Example (prioritised, 3-step):
/// `ReplayOptions(100000, 12, 5).prioritized(true).alpha(0.6).n_step(3)`.
struct ReplayOptions {
  ReplayOptions(int64_t capacity, int64_t state_dim, int64_t num_actions)
      : capacity_(capacity), state_dim_(state_dim), num_actions_(num_actions) {}
  /// Number of transitions kept; the oldest is overwritten when full.
  TORCH_ARG(int64_t, capacity);
  /// Size S of a state.
  TORCH_ARG(int64_t, state_dim);
  /// Number of actions A (width of the next-state masks).
  TORCH_ARG(int64_t, num_actions);
  /// Prioritised replay (sum tree) instead of uniform sampling.
  TORCH_ARG(bool, prioritized) = false;
  /// Priority exponent α: p_i = (|δ_i| + eps)^α (0 gives uniform).
  TORCH_ARG(double, alpha) = 0.6;
  /// Importance-sampling exponent β at the first sample() call …
  TORCH_ARG(double, beta_start) = 0.4;
  /// … annealed linearly to this value …
  TORCH_ARG(double, beta_end) = 1.0;
  /// … over this many sample() calls (then kept).
  TORCH_ARG(int64_t, beta_steps) = 100000;
  /// ε added to |δ| so that no transition gets priority 0.
  TORCH_ARG(double, eps) = 1e-6;
  /// n of the n-step returns (for NStepAccumulator; 1 = one-step transitions).
  TORCH_ARG(int64_t, n_step) = 1;
  /// γ of the n-step returns, and the discount of transitions added without one.
  TORCH_ARG(double, gamma) = 0.95;
  /// Refuse a buffer whose tensors would take more than this fraction of physical memory.
  TORCH_ARG(double, max_memory_fraction) = 0.5;
  /// Store every action's expected reward with each transition (Transitions::candidate_reward
  /// and candidate_valid, which add() then requires), for the reward head.
  TORCH_ARG(bool, candidate_rewards) = false;
  /// X > 0: store every row's curiosity window (Transitions::curiosity_obs [n + 1, X], curiosity_action [n],
  /// curiosity_mask [n, A] with n = n_step, which add() then requires), for the curiosity module
  /// (docs/design.md#curiosity). 0: none.
  TORCH_ARG(int64_t, curiosity_dim) = 0;
};

/// A sampled batch: the transitions, their slots and importance weights (1 for uniform).
struct ReplaySample {
  Transitions batch;
  torch::Tensor indices;  ///< int64 [B]: slots, for update_priorities
  torch::Tensor weights;  ///< float [B]: importance weights, max 1
};

class ReplayBuffer {
 public:
  /// Preallocates every field; m2as::Error for bad options or when the tensors would exceed
  /// max_memory_fraction of physical memory (the message names both sizes).
  explicit ReplayBuffer(ReplayOptions options);

  /// Bytes the tensors (and trees) of a buffer with these options take.
  static int64_t bytes_needed(const ReplayOptions& options);

  /// Appends the rows of `t` at the ring index (checks shapes and types; m2as::Error naming the
  /// field otherwise). Prioritised: new rows get the largest priority seen so far.
  void add(const Transitions& t);

  /// B transitions drawn with `gen`: uniform over the stored ones (with replacement), or
  /// prioritised by stratified sampling over B equal segments of the priority mass. Each field
  /// is one index_select. Advances the β schedule.
  ReplaySample sample(int64_t batch_size, at::Generator gen);

  /// Prioritised: sets p_i = (|δ_i| + eps)^α for the slots `indices` (int64 [B]) from their TD
  /// errors (float [B]). Does nothing for uniform replay.
  void update_priorities(const torch::Tensor& indices, const torch::Tensor& td_errors);

  /// The stored rows at slots `indices`.
  Transitions get(const torch::Tensor& indices) const;

  int64_t size() const { return size_; }
  int64_t capacity() const { return options_.capacity(); }
  /// The slot the next added row goes to.
  int64_t next_slot() const { return next_; }
  /// β of the next sample() call.
  double beta() const;
  /// Priority of slot i (prioritised replay; m2as::Error otherwise).
  double priority(int64_t i) const;
  const ReplayOptions& options() const { return options_; }

  /// Contents (the stored rows, ring index, priorities, β step) into / from an archive.
  /// load() checks that capacity, state and action sizes match and names what differs.
  void save(torch::serialize::OutputArchive& archive) const;
  void load(torch::serialize::InputArchive& archive);

 private:
  ReplayOptions options_;
  Transitions data_;  // preallocated [capacity, …]
  int64_t size_ = 0;
  int64_t next_ = 0;
  int64_t sample_calls_ = 0;
  std::unique_ptr<SumTree> tree_;  // prioritised only
  double max_priority_ = 1.0;
};

}  // namespace m2as::agents
