// The bimodal mixture of Gaussians of the FUSION paper (docs/design.md#data-sets): 10 classes, modality `a` on a
// circle (classes 0 and 9 coincide), modality `b` on a grid (5, 6, 7 and 8, 0 coincide).
#pragma once

#include "m2as/data/dataset.h"

namespace m2as::data {

struct MogOptions {
  /// Total number of samples before the train / test split.
  TORCH_ARG(int64_t, samples) = 60000;
  /// Fraction of samples in the test split (the paper: 99 / 1).
  TORCH_ARG(double, test_fraction) = 0.01;
  /// Noise standard deviation of modality `a`.
  TORCH_ARG(double, noise_a) = 0.1;
  /// Noise standard deviation of modality `b`.
  TORCH_ARG(double, noise_b) = 0.06;
  TORCH_ARG(uint64_t, seed) = 1;
};

/// Generates the whole set (classes uniform, each dimension min-max normalised to [0, 1] over
/// the whole set) and returns (train, test).
std::pair<Dataset, Dataset> make_mog(const MogOptions& options = {});

}  // namespace m2as::data
