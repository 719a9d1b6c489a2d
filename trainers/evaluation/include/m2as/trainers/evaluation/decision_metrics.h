// How a decision is judged (docs/design.md#metrics): most informative by the expected gains (or
// by the run's reward), and what acting greedily on an estimate decides.
#pragma once

#include <torch/torch.h>

#include <cstdint>

namespace m2as::trainers {

/// The decisions (int64 [B]) of acting greedily on `scores` [B, I] (−inf or < 0 padding, as in
/// most_informative): the best candidate, or NOP (= I) when no score exceeds `threshold`.
torch::Tensor greedy_decisions(const torch::Tensor& scores, int64_t I, double threshold);

/// The reward variant's scores: scale · gain − λ_d · distance, −inf where `gains` is padding (< 0).
torch::Tensor reward_scores(const torch::Tensor& gains, const torch::Tensor& distance, double scale,
                            double travel_cost);

/// Per decision (bool [B]): most informative? gains [B, I] (−1 padding), actions [B] (I =
/// NOP). When the best gain exceeds `threshold`, right means a candidate whose gain is at
/// least `ratio` × the best; otherwise only NOP is right.
torch::Tensor most_informative(const torch::Tensor& gains, const torch::Tensor& actions, int64_t I, double ratio,
                               double threshold);

}  // namespace m2as::trainers
