// What we measure on a trained M²VAE (SPEC §2): test ELBO of every subset decoding all
// modalities, latent coherence (a Gaussian naive-Bayes classifier fit on the joint encoder's
// training means, scored on every subset encoder's test means) and cross-modal reconstruction.
#pragma once

#include <torch/torch.h>

#include <map>
#include <string>

#include "m2as/data/dataset.h"
#include "m2as/torch_modules/m2vae.h"

namespace m2as::trainers {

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

/// Inputs of `ds` in the model's modality order (m2as::Error if one is missing).
std::vector<torch::Tensor> model_inputs(const M2VAE& model, const data::Dataset& ds);

struct VaeEvaluation {
  /// subset -> mean test ELBO (β = 1) decoding all modalities from q(z | S).
  std::map<std::string, double> test_elbo;
  /// subset -> accuracy of the joint-encoder classifier on that encoder's test means.
  std::map<std::string, double> coherence;
  /// subset -> modality not in it -> mean squared error per element of decode_m(mu_S).
  std::map<std::string, std::map<std::string, double>> cross_reconstruction_mse;
  /// subset -> test means [N, D_z] (for latent plots).
  std::map<std::string, torch::Tensor> test_means;
};

/// Evaluates in batches under NoGradGuard; `elbo_samples` z samples per test point, drawn
/// from a generator seeded with `seed` (same seed, same numbers).
VaeEvaluation evaluate_vae(M2VAE& model, const data::Dataset& train, const data::Dataset& test,
                           int64_t elbo_samples, uint64_t seed);

}  // namespace m2as::trainers
