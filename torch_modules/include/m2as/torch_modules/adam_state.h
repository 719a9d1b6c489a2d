// Adam's state in a checkpoint, keyed by each parameter's position in the optimizer's groups.
// LibTorch's own optimizer format keys the state by the parameters' addresses, so two saves of
// the same state give different bytes; this one gives the same bytes for the same state
// (docs/design.md#reliability), and reads LibTorch's format too (older checkpoints).
#pragma once

#include <torch/torch.h>

namespace m2as::torch_modules {

/// Writes every group's options and, per parameter (in group order), step, exp_avg, exp_avg_sq
/// and max_exp_avg_sq (AMSGrad) when the parameter has a state.
void save_adam_state(const torch::optim::Adam& optimizer, torch::serialize::OutputArchive& archive);

/// Restores what save_adam_state wrote (or LibTorch's own optimizer format); m2as::Error when
/// the stored parameter count or shapes differ from `optimizer`'s.
void load_adam_state(torch::optim::Adam& optimizer, torch::serialize::InputArchive& archive);

}  // namespace m2as::torch_modules
