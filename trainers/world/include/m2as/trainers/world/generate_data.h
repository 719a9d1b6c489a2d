// `m2as generate-data`: the data sets of docs/design.md#data-sets (mog, mnist-fashion, and the
// 2D world's env data set from a config) written in the stored form.
#pragma once

#include <torch/arg.h>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace m2as::trainers {

/// Example: `GenerateDataOptions().out("data/mog").seed(1)`; `config` set makes the env data set.
struct GenerateDataOptions {
  /// `mog` or `mnist-fashion` (without `config`).
  TORCH_ARG(std::string, dataset) = "mog";
  /// The folder for train.pt and test.pt (created).
  TORCH_ARG(std::string, out);
  /// A YAML config with `world` and `data` sections (configs/env.yaml): the env data set, with
  /// `sets` applied as --set overrides.
  TORCH_ARG(std::string, config);
  TORCH_ARG(std::vector<std::string>, sets);
  /// Overrides of the data set's own defaults (data.samples, data.seed, data.test_fraction
  /// for the env data set); unset: the data set's (or the config's) values.
  TORCH_ARG(std::optional<int64_t>, samples);
  TORCH_ARG(std::optional<uint64_t>, seed);
  TORCH_ARG(std::optional<double>, test_fraction);
  /// Where scripts/get_mnist_fashion.sh put the MNIST digits.
  TORCH_ARG(std::string, cache_dir) = ".cache/mnist-fashion";
};

/// Makes the data set (everything is read, checked and generated before the folder is created,
/// so a bad config writes nothing) and writes out/train.pt, out/test.pt (and out/generate.yaml,
/// the resolved config, for the env data set), with progress on stderr.
void run_generate_data(const GenerateDataOptions& options);

}  // namespace m2as::trainers
