// The M-headed DQN of docs/design.md#dqn (the meta-agent of the perceived environment): a shared trunk MLP
// on the robot-specific policy state and one head per sensing modality, each giving the I + 1
// Q-values of (a_1..a_I, NOP). A transition is evaluated through the head of the robot (the
// modality) that made it. The equivariant architecture (docs/design.md#equivariant-dqn) shares the
// trunk across the candidate slots instead, so that the Q-values permute with them.
#pragma once

#include <torch/torch.h>

#include <vector>

#include "m2as/core/enum_names.h"

namespace m2as::torch_modules {

/// How forward(state, head) routes each row through its modality's head.
enum class HeadDispatch {
  /// Rows are sorted by head (one stable sort), every head runs on its contiguous slice only,
  /// and the results are put back in the input order. Each head sees only its rows.
  kSelect,
  /// Every head runs on every row (forward_all) and each row's head is gathered. Costs M times
  /// the head FLOPs but fewer operators.
  kGather,
};

/// How the network reads the policy state.
enum class DQNArchitecture {
  /// The paper's: one trunk MLP on the whole state [B, S], each head gives the A Q-values.
  kConcat,
  /// Deep Sets (Zaheer et al., NeurIPS 2017; docs/design.md#equivariant-dqn): the trunk encodes
  /// each candidate slot's own features φ_i = f(x_i); a context c = [mean_i φ_i, max_i φ_i];
  /// head m scores Q_i = g_m([φ_i, c]) for every slot and NOP as Q_NOP = g_m([e_NOP, c]) with a
  /// learnt token e_NOP. Reordering the slots reorders Q_1..Q_I the same way; NOP does not move.
  kEquivariant,
};

/// Options of MultiHeadDQN. Example (docs/design.md#benchmarks, I = 4, M = 3):
/// `MultiHeadDQNOptions(12, 5, 3).trunk_hidden({128, 128}).head_hidden({64})`.
struct MultiHeadDQNOptions {
  MultiHeadDQNOptions(int64_t state_dim, int64_t num_actions, int64_t num_heads)
      : state_dim_(state_dim), num_actions_(num_actions), num_heads_(num_heads) {}
  /// Size S of the policy state (3·I for (μ ∈ R², D) per candidate).
  TORCH_ARG(int64_t, state_dim);
  /// Number of actions A = I + 1 (the candidates and NOP).
  TORCH_ARG(int64_t, num_actions);
  /// Number of heads M, one per modality.
  TORCH_ARG(int64_t, num_heads);
  /// Hidden sizes of the shared trunk S → … (ReLU after every layer).
  TORCH_ARG(std::vector<int64_t>, trunk_hidden) = std::vector<int64_t>{128, 128};
  /// Hidden sizes of each head trunk_out → … → A (ReLU between, linear output).
  TORCH_ARG(std::vector<int64_t>, head_hidden) = std::vector<int64_t>{64};
  /// Routing of rows to heads in forward(state, head) (acting, and the autograd DQN update, which
  /// was 4–10 % faster with kSelect at the sizes of docs/design.md#benchmarks); both give the same
  /// values up to rounding. The fused update groups its rows itself (forward_sorted).
  TORCH_ARG(HeadDispatch, dispatch) = HeadDispatch::kSelect;
  TORCH_ARG(DQNArchitecture, architecture) = DQNArchitecture::kConcat;
  /// kEquivariant only: the widths of the per-candidate blocks of the state, in state order; a
  /// block of width w holds I consecutive groups of w values, one per slot (the perceived
  /// environment's (μ, D [, σ] [, visits]) is {latent, 1 [, latent] [, M]}). Σ widths · I = S.
  TORCH_ARG(std::vector<int64_t>, candidate_blocks) = std::vector<int64_t>{};
  /// kEquivariant only: each head scores an action by two numbers, Q = R̂ + Ĉ, the immediate
  /// reward R̂ (which the agent regresses on every candidate's known expected reward) and the
  /// rest Ĉ (learnt by TD from the taken action); docs/design.md#reward-head. forward() gives Q.
  TORCH_ARG(bool, reward_head) = false;
  /// kEquivariant only: the last candidate block is pairwise (width I: slot i's entry j relates slot i to slot j,
  /// the perceived environment's legs). The per-slot trunk does not read it; one set layer (docs/design.md#set-layer)
  /// passes messages between the slots along it, e_ij = ReLU(U φ_i + V φ_j + w L_ij + b), m_i = mean_j e_ij, and
  /// every action's head input gains the slot's message (NOP's: mean_i m_i).
  TORCH_ARG(bool, pairwise) = false;
};

/// The layer inputs of a forward_sorted pass, what backward_sorted needs (docs/design.md#dqn-update).
struct MultiHeadDQNTape {
  /// Input of every trunk layer, then the trunk's output (after its ReLU): |trunk| + 1 tensors.
  std::vector<torch::Tensor> trunk;
  /// heads[m]: the input of every layer of head m, on head m's rows.
  std::vector<std::vector<torch::Tensor>> heads;
  /// Rows of each head (consecutive, in head order).
  std::vector<int64_t> counts;
};

class MultiHeadDQNImpl : public torch::nn::Module {
 public:
  explicit MultiHeadDQNImpl(MultiHeadDQNOptions options);

  /// Q-values of each row through the head of its modality: state float [B, S], head int64 [B]
  /// with values in [0, M) → [B, A].
  torch::Tensor forward(const torch::Tensor& state, const torch::Tensor& head);
  /// Q-values of every head: [B, M, A].
  torch::Tensor forward_all(const torch::Tensor& state);

  /// Shared trunk features [B, trunk_out]; kEquivariant: every action's head input
  /// [B, A, 3·trunk_out] (the slot's or NOP's encoding, then the context), [B, A, 4·trunk_out] with
  /// `pairwise` (the encoding, the set layer's message, the context).
  torch::Tensor features(const torch::Tensor& state);
  /// Head m on trunk features: [B, A].
  torch::Tensor head_forward(int64_t m, const torch::Tensor& features);
  /// Head m's outputs before they are added up: [B, A, P] with P = 2 (R̂, Ĉ) for reward_head,
  /// else P = 1 (Q). head_forward is their sum over the last dimension.
  torch::Tensor head_parts(int64_t m, const torch::Tensor& features);
  /// head_parts of each row's own head, routed by `dispatch`: [B, A, P] (forward(state, head) is
  /// its sum over P).
  torch::Tensor forward_parts(const torch::Tensor& state, const torch::Tensor& head);

  /// Q-values [B, A] of rows sorted by head: the first counts[0] rows go through head 0, the next
  /// counts[1] through head 1, … (Σ counts = B). Equals forward(state, head) for that head vector,
  /// without sorting, and never builds an autograd graph. With `tape` it keeps every layer's
  /// input for backward_sorted. kConcat only (c10::Error otherwise), as is backward_sorted.
  torch::Tensor forward_sorted(const torch::Tensor& state, const std::vector<int64_t>& counts,
                               MultiHeadDQNTape* tape = nullptr);
  /// Writes into each parameter's grad() the gradient of Σ_b Σ_a grad_q[b, a] · Q(s_b)_a for the
  /// pass kept in `tape`, by the chain rule through the Linear and ReLU layers written out
  /// (docs/design.md#dqn-update): no autograd graph, no allocation for the weight gradients. A
  /// head without rows gets zero gradients. Undefined grads are created.
  void backward_sorted(const MultiHeadDQNTape& tape, const torch::Tensor& grad_q);

  /// Redraws every parameter from LibTorch's default Linear initialisation
  /// (U(±1/√fan_in) for weights and biases) with `gen`, so that a seed alone fixes the net.
  void reset_parameters(at::Generator gen);

  const MultiHeadDQNOptions& options() const { return options_; }

  /// Layer access for the TorchScript export: the trunk and head m (Linear layers), and the
  /// learnt NOP token of kEquivariant (undefined otherwise).
  torch::nn::ModuleList trunk() const { return trunk_; }
  torch::nn::ModuleList head(int64_t m) const { return heads_[m]; }
  const torch::Tensor& nop_token() const { return nop_; }
  /// Size of the per-slot input of the equivariant trunk (the non-pairwise blocks' widths).
  int64_t slot_width() const;
  /// Size of the trunk's output (per slot for kEquivariant).
  int64_t trunk_out() const;

 private:
  bool equivariant() const { return options_.architecture() == DQNArchitecture::kEquivariant; }
  int64_t outputs_per_action() const { return options_.reward_head() ? 2 : 1; }
  torch::Tensor equivariant_features(const torch::Tensor& state);

  MultiHeadDQNOptions options_;
  torch::Tensor nop_;
  // The set layer of `pairwise` (undefined otherwise): U, V [H, H], w, b [H].
  torch::Tensor set_self_, set_other_, set_leg_, set_bias_;
  torch::nn::ModuleList trunk_;
  std::vector<torch::nn::ModuleList> heads_;
};

TORCH_MODULE(MultiHeadDQN);

/// Copies every parameter and buffer of `from` into `to` (same options), without autograd.
void copy_parameters(const MultiHeadDQN& from, MultiHeadDQN& to);

}  // namespace m2as::torch_modules

namespace m2as {
/// select, gather.
template <>
const EnumNames<torch_modules::HeadDispatch>& enum_names<torch_modules::HeadDispatch>();
/// concat, equivariant.
template <>
const EnumNames<torch_modules::DQNArchitecture>& enum_names<torch_modules::DQNArchitecture>();
}  // namespace m2as
