// The stored form of every data set (docs/design.md#data-sets): one file per split, written with
// torch::pickle_save of a c10::Dict<std::string, at::Tensor> holding a float32 [N, D_m] tensor
// per modality name and an int64 `label` [N]. Python's torch.load reads it as a dict of tensors.
#pragma once

#include <torch/torch.h>

#include <map>
#include <string>
#include <vector>

namespace m2as::data {

/// Class labels are below this: classifiers fit one Gaussian per class up to the largest label,
/// so a corrupted label (one flipped bit gives 16 777 222) would otherwise cost hours.
constexpr int64_t kMaxClasses = 65536;

/// The files of a data set folder (what `m2as generate-data` writes and `m2as pretrain` reads).
inline constexpr const char* kTrainFile = "train.pt";
inline constexpr const char* kTestFile = "test.pt";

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

/// Writes `ds` to `path` (validated first; written atomically through core/atomic_file.h,
/// so a good file is never half overwritten). The folder must exist; an empty `ds` (0 rows) is
/// refused, since load_dataset refuses it too.
void save_dataset(const Dataset& ds, const std::string& path);

/// Reads and validates a stored split. Throws m2as::Error naming `path` and the problem for an
/// unreadable file, a value that is not a dict of tensors, missing keys, wrong dtype or shape,
/// NaN / Inf, negative labels or labels >= kMaxClasses, zero rows, or a mismatch with `schema` (a schema modality
/// missing, an extra modality in the file, a different size). Modality order: the schema's when
/// given, else the file's (pickled dicts keep insertion order; save_dataset writes the
/// modalities in `ds.modalities` order, then `label`).
Dataset load_dataset(const std::string& path, const DatasetSchema& schema = {});

/// Splits `ds` into (train, test) with `test_fraction` of the rows in test, after a seeded
/// shuffle: test = the first round(N · test_fraction) rows (at least 1 when test_fraction > 0)
/// of torch::randperm(N) drawn from a CPU generator seeded with `seed`, train = the rest, both
/// in that shuffled order. The same (ds, test_fraction, seed) gives the same split.
std::pair<Dataset, Dataset> split_dataset(const Dataset& ds, double test_fraction, uint64_t seed);

/// "float32", "int64", ... : the Python name of a dtype, for error messages.
std::string dtype_name(c10::ScalarType type);
/// "float32 [10, 3]" (or "an undefined tensor"): a tensor's dtype and shape, for error messages.
std::string describe_tensor(const torch::Tensor& t);

}  // namespace m2as::data
