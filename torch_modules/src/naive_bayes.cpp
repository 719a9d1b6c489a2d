// Gaussian naive Bayes on embeddings (docs/design.md#evaluation).
#include "m2as/torch_modules/naive_bayes.h"

#include <cmath>
#include <limits>

namespace m2as::torch_modules {

void GaussianNaiveBayes::fit(const torch::Tensor& X, const torch::Tensor& y, int64_t num_classes) {
  TORCH_CHECK(X.dim() == 2 && y.dim() == 1 && X.size(0) == y.size(0), "GaussianNaiveBayes: X [N, D], y [N]");
  auto Xd = X.to(torch::kDouble);
  const int64_t D = X.size(1);
  means_ = torch::zeros({num_classes, D}, torch::kDouble);
  vars_ = torch::ones({num_classes, D}, torch::kDouble);
  log_prior_ = torch::full({num_classes}, -std::numeric_limits<double>::infinity(), torch::kDouble);
  const double eps = var_smoothing_ * Xd.var(0, /*unbiased=*/false).max().item<double>();
  for (int64_t c = 0; c < num_classes; ++c) {
    auto rows = Xd.index({y == c});
    if (rows.size(0) == 0) continue;
    means_[c] = rows.mean(0);
    vars_[c] = rows.var(0, /*unbiased=*/false) + eps;
    log_prior_[c] = std::log(static_cast<double>(rows.size(0)) / static_cast<double>(X.size(0)));
  }
  vars_ = vars_.clamp_min(std::max(eps, 1e-300));
}

void GaussianNaiveBayes::set_state(torch::Tensor means, torch::Tensor variances, torch::Tensor log_prior) {
  TORCH_CHECK(means.dim() == 2 && variances.sizes() == means.sizes() && log_prior.dim() == 1 &&
                  log_prior.size(0) == means.size(0),
              "GaussianNaiveBayes: state must be means [C, D], variances [C, D], log_prior [C]");
  means_ = means.to(torch::kDouble);
  vars_ = variances.to(torch::kDouble);
  log_prior_ = log_prior.to(torch::kDouble);
}

torch::Tensor GaussianNaiveBayes::joint_log_likelihood(const torch::Tensor& X) const {
  TORCH_CHECK(means_.defined(), "GaussianNaiveBayes: fit first");
  auto Xd = X.to(torch::kDouble).unsqueeze(1);  // [N, 1, D]
  auto ll = -0.5 * ((Xd - means_).pow(2) / vars_ + vars_.log() + std::log(2 * M_PI)).sum(2);
  return ll + log_prior_;
}

torch::Tensor GaussianNaiveBayes::predict_proba(const torch::Tensor& X) const {
  return torch::softmax(joint_log_likelihood(X), 1);
}

torch::Tensor GaussianNaiveBayes::predict(const torch::Tensor& X) const { return joint_log_likelihood(X).argmax(1); }

double GaussianNaiveBayes::accuracy(const torch::Tensor& X, const torch::Tensor& y) const {
  return predict(X).eq(y).to(torch::kDouble).mean().item<double>();
}

}  // namespace m2as::torch_modules
