// The class belief of docs/design.md#class-belief (see class_belief.h).
#include "m2as/envs/perceived/class_belief.h"

#include <limits>
#include <utility>

#include <fmt/format.h>

#include "m2as/core/error.h"

namespace m2as::envs {

ClassBelief::ClassBelief(std::vector<torch_modules::GaussianNaiveBayes> by_subset, torch::Tensor log_prior,
                         double smoothing)
    : by_subset_(std::move(by_subset)), log_prior_(log_prior.to(torch::kDouble)), smoothing_(smoothing) {
  if (!(smoothing >= 0.0 && smoothing < 1.0))
    throw Error(fmt::format("class belief: smoothing must be in [0, 1), got {}", smoothing));
  const size_t S = by_subset_.size();
  if (S < 2 || (S & (S - 1)) != 0)
    throw Error(fmt::format("class belief: need one classifier per subset mask 0 .. 2^M - 1, got {}", S));
  if (log_prior_.dim() != 1) throw Error("class belief: the log prior must be [C]");
  for (size_t s = 1; s < S; ++s)
    if (!by_subset_[s].means().defined() || by_subset_[s].means().size(0) != log_prior_.size(0))
      throw Error(
          fmt::format("class belief: the classifier of subset {} is missing or has another class count than the "
                      "prior's {}",
                      s, log_prior_.size(0)));
}

int ClassBelief::num_modalities() const {
  int m = 0;
  while ((size_t{1} << m) < by_subset_.size()) ++m;
  return m;
}

torch::Tensor ClassBelief::log_posterior(const torch::Tensor& mu, const std::vector<int64_t>& visits) const {
  if (!defined()) throw Error("class belief: not set");
  const int64_t R = mu.size(0);
  auto out = log_prior_.unsqueeze(0).expand({R, num_classes()}).clone();
  std::vector<std::vector<int64_t>> rows(by_subset_.size());
  for (int64_t r = 0; r < R; ++r) {
    const auto v = static_cast<size_t>(visits[r]);
    if (v >= by_subset_.size()) throw Error(fmt::format("class belief: visit mask {} out of range", v));
    if (v != 0) rows[v].push_back(r);
  }
  for (size_t s = 1; s < rows.size(); ++s) {
    if (rows[s].empty()) continue;
    auto idx = torch::tensor(rows[s]);
    auto p = torch::softmax(by_subset_[s].joint_log_likelihood(mu.index_select(0, idx)), 1);
    out.index_put_({idx}, ((1.0 - smoothing_) * p + smoothing_ * log_prior_.exp()).log());
  }
  return out;
}

torch::Tensor ClassBelief::information(const torch::Tensor& mu_before, const std::vector<int64_t>& visits_before,
                                       const torch::Tensor& mu_after, const std::vector<int64_t>& visits_after) const {
  auto lb = log_posterior(mu_before, visits_before), la = log_posterior(mu_after, visits_after);
  // Σ_c p_a (log p_a − log p_b); classes impossible after (p_a = 0) add nothing.
  auto term = torch::where(la > -std::numeric_limits<double>::infinity(), la.exp() * (la - lb), torch::zeros_like(la));
  return term.sum(1).clamp_min(0.0).to(torch::kFloat);
}

}  // namespace m2as::envs
