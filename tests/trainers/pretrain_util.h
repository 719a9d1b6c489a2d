// The small, fast `mog` pretraining config of the config and pretraining tests.
#pragma once

#include <string>

#include "m2as/trainers/run/config.h"

namespace m2as::testing {

/// seed 3, one thread, 6000 mog samples, a small M²VAE, 2 epochs; `extra` YAML is appended.
inline trainers::Config small_mog(const std::string& extra = "") {
  return trainers::Config::parse(
      "seed: 3\nthreads: 1\n"
      "data: {dataset: mog, samples: 6000, test_fraction: 0.05}\n"
      "model: {trunk_hidden: [64], fusion_hidden: [32], decoder_hidden: [64]}\n"
      "train: {epochs: 2, batch_size: 128}\n"
      "eval: {elbo_samples: 1}\n" +
          extra,
      "small_mog.yaml");
}

}  // namespace m2as::testing
