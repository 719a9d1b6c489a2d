// What we measure on a trained M²VAE (docs/design.md#m2vae): test ELBO of every subset decoding all
// modalities, latent coherence (a Gaussian naive-Bayes classifier fit on the joint encoder's
// training means, scored on every subset encoder's test means) and cross-modal reconstruction.
#pragma once

#include <torch/torch.h>

#include <map>
#include <string>

#include "m2as/data/dataset.h"
#include "m2as/torch_modules/m2vae.h"
#include "m2as/torch_modules/naive_bayes.h"

namespace m2as::trainers {

/// Inputs of `ds` in the model's modality order (m2as::Error if one is missing).
std::vector<torch::Tensor> model_inputs(const torch_modules::M2VAE& model, const data::Dataset& ds);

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
VaeEvaluation evaluate_vae(torch_modules::M2VAE& model, const data::Dataset& train, const data::Dataset& test,
                           int64_t elbo_samples, uint64_t seed);

}  // namespace m2as::trainers
