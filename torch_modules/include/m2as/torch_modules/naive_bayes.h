// The classifier of docs/design.md#evaluation on M²VAE embeddings: Gaussian naive Bayes. The evaluation scores
// PoI classification with it and the perceived environment turns embeddings into class
// beliefs with it (one per subset of modalities: envs::ClassBelief in envs/perceived/class_belief.h).
#pragma once

#include <torch/torch.h>

namespace m2as::torch_modules {

/// Gaussian naive Bayes: per class a prior and an axis-aligned Gaussian; variances get
/// `var_smoothing` × the largest feature variance added (as scikit-learn does).
class GaussianNaiveBayes {
 public:
  explicit GaussianNaiveBayes(double var_smoothing = 1e-9) : var_smoothing_(var_smoothing) {}
  /// X float [N, D], y int64 [N] with classes in [0, num_classes).
  void fit(const torch::Tensor& X, const torch::Tensor& y, int64_t num_classes);
  /// log p(c) + log p(x | c), [N, C]; classes absent in training get -inf.
  torch::Tensor joint_log_likelihood(const torch::Tensor& X) const;
  /// Class posteriors p(c | x), [N, C].
  torch::Tensor predict_proba(const torch::Tensor& X) const;
  torch::Tensor predict(const torch::Tensor& X) const;
  double accuracy(const torch::Tensor& X, const torch::Tensor& y) const;
  const torch::Tensor& means() const { return means_; }
  const torch::Tensor& variances() const { return vars_; }
  const torch::Tensor& log_prior() const { return log_prior_; }
  /// Restores a fitted classifier (what checkpoints store): [C, D], [C, D], [C].
  void set_state(torch::Tensor means, torch::Tensor variances, torch::Tensor log_prior);

 private:
  double var_smoothing_;
  torch::Tensor means_, vars_, log_prior_;
};

}  // namespace m2as::torch_modules
