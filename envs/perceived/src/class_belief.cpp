// The class belief of docs/design.md#class-belief (see class_belief.h).
#include "m2as/envs/perceived/class_belief.h"

#include <cmath>
#include <limits>
#include <utility>

#include <fmt/format.h>

#include "m2as/core/error.h"

namespace m2as::envs {
namespace {

constexpr double kMinusInf = -std::numeric_limits<double>::infinity();

// Σ_c p_a (log p_a − log p_b) over the last dimension; classes impossible after (p_a = 0) add nothing.
torch::Tensor kl_last(const torch::Tensor& la, const torch::Tensor& lb) {
  auto term = torch::where(la > kMinusInf, la.exp() * (la - lb), torch::zeros_like(la));
  return term.sum(-1).clamp_min(0.0);
}

}  // namespace

ClassBelief::ClassBelief(std::vector<torch_modules::GaussianNaiveBayes> by_modality, torch::Tensor log_prior,
                         double smoothing)
    : by_modality_(std::move(by_modality)), log_prior_(log_prior.to(torch::kDouble)), smoothing_(smoothing) {
  if (!(smoothing >= 0.0 && smoothing < 1.0))
    throw Error(fmt::format("class belief: smoothing must be in [0, 1), got {}", smoothing));
  if (by_modality_.empty()) throw Error("class belief: need one class likelihood per modality, got none");
  if (log_prior_.dim() != 1) throw Error("class belief: the log prior must be [C]");
  for (size_t m = 0; m < by_modality_.size(); ++m) {
    const auto& means = by_modality_[m].means();
    if (!means.defined() || means.size(0) != log_prior_.size(0))
      throw Error(fmt::format(
          "class belief: the class likelihood of modality {} is missing or has another class count than the prior's {}",
          m, log_prior_.size(0)));
    if (means.size(1) != by_modality_[0].means().size(1))
      throw Error(fmt::format("class belief: modality {} reads {} values, modality 0 {}", m, means.size(1),
                              by_modality_[0].means().size(1)));
  }
}

torch::Tensor ClassBelief::log_gaussians(int modality, const torch::Tensor& y) const {
  if (modality < 0 || modality >= num_modalities())
    throw Error(fmt::format("class belief: no modality {} (it has {})", modality, num_modalities()));
  const auto& nb = by_modality_[modality];
  auto d = y.to(torch::kDouble).unsqueeze(-2) - nb.means();  // [..., C, D]
  return -0.5 * (d.pow(2) / nb.variances() + nb.variances().log() + std::log(2 * M_PI)).sum(-1);
}

torch::Tensor ClassBelief::log_likelihood(int modality, const torch::Tensor& y) const {
  if (!defined()) throw Error("class belief: not set");
  auto lg = log_gaussians(modality, y);
  if (smoothing_ == 0.0) return lg;
  auto log_marginal = torch::logsumexp(lg + log_prior_, -1, /*keepdim=*/true);  // log p_m(y)
  return torch::logaddexp(std::log(1.0 - smoothing_) + lg, std::log(smoothing_) + log_marginal);
}

torch::Tensor ClassBelief::update(const torch::Tensor& log_belief, int modality, const torch::Tensor& y) const {
  auto joint = log_belief.to(torch::kDouble) + log_likelihood(modality, y);
  return joint - torch::logsumexp(joint, -1, /*keepdim=*/true);
}

torch::Tensor ClassBelief::expected_information(const torch::Tensor& log_belief, int modality,
                                                const torch::Tensor& nodes) const {
  if (!defined()) throw Error("class belief: not set");
  const int64_t R = log_belief.size(0), D = reading_dim();
  if (!((nodes.dim() == 2 || (nodes.dim() == 3 && nodes.size(0) == R)) && nodes.size(-1) == D))
    throw Error(fmt::format("class belief: expected-information nodes must be [S, {0}] or [{1}, S, {0}]", D, R));
  const auto& nb = by_modality_.at(modality);
  const auto n = nodes.to(torch::kDouble);
  // Readings of each class at each node: [C, S, D] (shared nodes) or [R, C, S, D].
  auto y = nb.means().unsqueeze(1) + nb.variances().sqrt().unsqueeze(1) * (n.dim() == 2 ? n : n.unsqueeze(1));
  auto ll = log_likelihood(modality, y);                        // [(R,) C, S, C']
  auto lb = log_belief.to(torch::kDouble).view({R, 1, 1, -1});  // [R, 1, 1, C']
  auto joint = lb + ll;
  auto post = joint - torch::logsumexp(joint, -1, /*keepdim=*/true);
  auto per_class = kl_last(post, lb.expand_as(post)).mean(2);  // [R, C]: E_{y ~ N_c} KL(b' ‖ b)
  auto weight = (1.0 - smoothing_) * log_belief.to(torch::kDouble).exp() + smoothing_ * log_prior_.exp();
  return (weight * per_class).sum(1);
}

torch::Tensor ClassBelief::information(const torch::Tensor& log_after, const torch::Tensor& log_before) {
  return kl_last(log_after.to(torch::kDouble), log_before.to(torch::kDouble));
}

}  // namespace m2as::envs
