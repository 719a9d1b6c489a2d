// The stored form of every data set (SPEC §3): one file per split, written with
// torch::pickle_save of a c10::Dict<std::string, at::Tensor> holding a float32 [N, D_m] tensor
// per modality name and an int64 `label` [N]. Python's torch.load reads it as a dict of tensors.
#pragma once

#include <torch/torch.h>

#include <map>
#include <string>
#include <vector>

namespace m2as::data {

/// One split of a multi-modal data set: per modality a float32 [N, D_m] tensor, and labels.
struct Dataset {
  /// Modality names in their canonical order (the configuration's order).
  std::vector<std::string> modalities;
  /// name -> float32 [N, D_m], contiguous.
  std::map<std::string, torch::Tensor> inputs;
  /// int64 [N] class labels.
  torch::Tensor labels;

  int64_t size() const { return labels.defined() ? labels.size(0) : 0; }
  int64_t dim(const std::string& modality) const;
  /// Rows `index` (int64 [B]) of every tensor, in the same modality order.
  Dataset select(const torch::Tensor& index) const;
  /// Checks shapes, dtypes, finiteness and label range; throws m2as::Error naming `where`.
  void validate(const std::string& where) const;
};

/// What a loader expects of a stored split; empty fields are not checked.
struct DatasetSchema {
  /// Expected modality names and sizes, in order (checked when non-empty).
  std::vector<std::pair<std::string, int64_t>> modalities;
};

/// Writes `ds` to `path` (temporary file + rename, so a good file is never half overwritten).
void save_dataset(const Dataset& ds, const std::string& path);

/// Reads and validates a stored split. Throws m2as::Error naming `path` and the problem for an
/// unreadable file, a value that is not a dict of tensors, missing keys, wrong dtype or shape,
/// NaN / Inf, negative labels, or a mismatch with `schema`. Modality order: the schema's when
/// given, else sorted by name (pickled dicts keep insertion order, which we also honour).
Dataset load_dataset(const std::string& path, const DatasetSchema& schema = {});

/// Splits `ds` into (train, test) with `test_fraction` of the rows in test, after a seeded
/// shuffle.
std::pair<Dataset, Dataset> split_dataset(const Dataset& ds, double test_fraction, uint64_t seed);

}  // namespace m2as::data
