// The team transitions of value decomposition (VDN, Sunehag et al., AAMAS 2018; docs/design.md#vdn): one row per world
// and joint step holding its K robots' transitions side by side, so that the replay, its n-step returns and its
// prioritisation work on them unchanged and the update can sum the robots' Q-values.
#pragma once

#include <torch/torch.h>

#include "m2as/agents/transitions.h"

namespace m2as::agents {

/// Codes int64 [B] of per-robot values int64 [B, K] in [−1, base − 1) (−1: the robot does not act): Σ_k (v_k + 1) ·
/// base^k, what a team row's `head` and `action` hold.
torch::Tensor encode_team(const torch::Tensor& values, int64_t base);
/// The inverse of encode_team: int64 [B, K].
torch::Tensor decode_team(const torch::Tensor& codes, int64_t robots, int64_t base);

/// The team rows of per-robot transitions `t` of batch rows `rows` (int64 [n], row = world · K + robot, worlds in
/// ascending order): one row per world present, state [W, K · S] and next_state [W, K · S] (zeros for robots without
/// a row), next_mask [W, K · A] (false there), head and action encode_team'd with bases M + 1 and A + 1, reward the
/// world's (its first row's: a team reward), done 1 when `world_done` (bool [W]) says so. `worlds` receives the
/// world of each team row.
Transitions join_team(const Transitions& t, const torch::Tensor& rows, int64_t robots, int64_t num_heads,
                      const torch::Tensor& world_done_of_row, torch::Tensor* worlds = nullptr);

}  // namespace m2as::agents
