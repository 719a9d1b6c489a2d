// The most-informative-action judgement of docs/design.md#metrics.
#include "m2as/trainers/evaluation/decision_metrics.h"

#include <limits>

namespace m2as::trainers {

torch::Tensor most_informative(const torch::Tensor& gains, const torch::Tensor& actions, int64_t I, double ratio,
                               double threshold) {
  auto best = gains.amax(1);
  auto nop = actions.eq(I);
  auto chosen = gains.gather(1, actions.clamp_max(I - 1).unsqueeze(1)).squeeze(1);
  auto informative = best > threshold;
  return torch::where(informative, nop.logical_not() & (chosen >= ratio * best), nop);
}

torch::Tensor greedy_decisions(const torch::Tensor& scores, int64_t I, double threshold) {
  auto [best, arg] = scores.max(1);
  return torch::where(best > threshold, arg, torch::full_like(arg, I));
}

torch::Tensor reward_scores(const torch::Tensor& gains, const torch::Tensor& distance, double scale,
                            double travel_cost) {
  auto v = gains * scale - distance * travel_cost;
  return v.masked_fill(gains < 0, -std::numeric_limits<float>::infinity());
}

}  // namespace m2as::trainers
