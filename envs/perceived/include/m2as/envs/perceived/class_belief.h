// The perceived environment's class belief of docs/design.md#class-belief: p(c | μ_n, V_n), a Gaussian naive Bayes per
// subset of observing modalities mixed with the class prior; the class_kl reward is the KL of it after and before.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <vector>

#include "m2as/torch_modules/naive_bayes.h"

namespace m2as::envs {

/// The perceived environment's belief about a PoI's class, p(c | μ_n, V_n): the class prior
/// before any observation, afterwards a Gaussian naive Bayes for the subset of modalities that
/// have observed the PoI, fit on that subset encoder's means of the pretraining data (so a
/// camera-only embedding of a red object is read as "red: class 1, 2 or 3", not as the joint
/// classifier's single guess). A naive Bayes on near-deterministic embeddings is
/// overconfident, so its posterior is mixed with the prior: (1 − ε) p + ε p(c), which bounds
/// the information of one observation by log(1 / (ε min p(c))).
class ClassBelief {
 public:
  ClassBelief() = default;
  /// `by_subset[s]` is the classifier of subset mask s (bit m: VAE modality m) for
  /// s = 1 .. 2^M − 1; entry 0 is unused. `log_prior` [C]: log p(c) before any observation.
  ClassBelief(std::vector<torch_modules::GaussianNaiveBayes> by_subset, torch::Tensor log_prior,
              double smoothing = 0.01);
  bool defined() const { return log_prior_.defined(); }
  int64_t num_classes() const { return log_prior_.size(0); }
  int num_modalities() const;
  /// log p(c | μ, v), double [R, C], for means μ [R, D] and visit masks v (one per row).
  torch::Tensor log_posterior(const torch::Tensor& mu, const std::vector<int64_t>& visits) const;
  /// KL(after ‖ before) per row, float [R]: the class information an observation added.
  torch::Tensor information(const torch::Tensor& mu_before, const std::vector<int64_t>& visits_before,
                            const torch::Tensor& mu_after, const std::vector<int64_t>& visits_after) const;
  const std::vector<torch_modules::GaussianNaiveBayes>& by_subset() const { return by_subset_; }
  const torch::Tensor& log_prior() const { return log_prior_; }

 private:
  std::vector<torch_modules::GaussianNaiveBayes> by_subset_;
  torch::Tensor log_prior_;
  double smoothing_ = 0.01;
};

}  // namespace m2as::envs
