// TorchScript export of a trained M-headed DQN (docs/design.md#dqn, #interfaces): a torch::jit::Module built in C++
// with the network's parameters registered and its methods defined in TorchScript source, so
// that torch::jit::load (C++) and torch.jit.load (Python) give the C++ module's outputs exactly.
#pragma once

#include <torch/script.h>
#include <torch/torch.h>

#include <string>
#include <vector>

#include "m2as/torch_modules/multi_head_dqn.h"

namespace m2as::trainers {

/// The TorchScript source of the methods:
/// - `forward(state: Tensor [B, S] float, modality: Tensor [B] int64) -> Tensor [B, A]`: Q-values
///   through each row's head, op for op as MultiHeadDQNImpl::forward;
/// - `act(state, modality, mask: Tensor [B, A] bool) -> Tensor [B] int64`: the greedy valid
///   action (argmax of Q with the invalid entries set to −inf);
/// - `forward_all(state) -> Tensor [B, M, A]`, `state_dim()`, `num_actions()`, `num_heads()`,
///   `modality_names()` (the given names, or `head0`, `head1`, … when none are given).
std::string policy_script_source(const torch_modules::MultiHeadDQN& network,
                                 const std::vector<std::string>& modality_names = {});

/// The module (parameters copied, detached).
torch::jit::Module export_policy_module(const torch_modules::MultiHeadDQN& network,
                                        const std::vector<std::string>& modality_names = {});

/// Writes the module to `path` (atomically, core/atomic_file.h); m2as::Error if it cannot be written.
void export_policy(const torch_modules::MultiHeadDQN& network, const std::string& path,
                   const std::vector<std::string>& modality_names = {});

/// `m2as export policy`: the trained network of a checkpoint of `m2as train`, exported to `out`.
void run_export_policy(const std::string& checkpoint, const std::string& out);

}  // namespace m2as::trainers
