// The stored form of every data set (docs/design.md#data-sets): a torch::pickle_save'd
// c10::Dict<std::string, at::Tensor> with a float32 [N, D_m] tensor per modality and an int64
// `label` [N]; validation of that form, row selection and the seeded train / test split.
#include "m2as/data/dataset.h"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>

#include "m2as/core/atomic_file.h"
#include "m2as/core/error.h"
#include "m2as/data/torch_file.h"

namespace m2as::data {

namespace {

constexpr const char* kLabelKey = "label";

[[noreturn]] void fail(const std::string& where, const std::string& what) {
  throw Error(fmt::format("{}: {}", where, what));
}

std::string join(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
  return out.empty() ? "(none)" : out;
}

}  // namespace

std::string dtype_name(c10::ScalarType t) {
  switch (t) {
    case c10::kFloat:
      return "float32";
    case c10::kDouble:
      return "float64";
    case c10::kHalf:
      return "float16";
    case c10::kBFloat16:
      return "bfloat16";
    case c10::kLong:
      return "int64";
    case c10::kInt:
      return "int32";
    case c10::kShort:
      return "int16";
    case c10::kChar:
      return "int8";
    case c10::kByte:
      return "uint8";
    case c10::kBool:
      return "bool";
    default:
      return c10::toString(t);
  }
}

std::string describe_tensor(const torch::Tensor& t) {
  if (!t.defined()) return "an undefined tensor";
  std::string shape;
  for (int64_t d = 0; d < t.dim(); ++d) shape += (d ? ", " : "") + std::to_string(t.size(d));
  return fmt::format("{} [{}]", dtype_name(t.scalar_type()), shape);
}

int64_t Dataset::dim(const std::string& modality) const {
  auto it = inputs.find(modality);
  if (it == inputs.end() || !it->second.defined() || it->second.dim() != 2) {
    fail("data set", fmt::format("modality '{}': expected one of the data set's modalities ({}), got "
                                 "no such [N, D] tensor",
                                 modality, join(modalities)));
  }
  return it->second.size(1);
}

Dataset Dataset::select(const torch::Tensor& index) const {
  const int64_t n = size();
  if (!index.defined() || index.dim() != 1 ||
      (index.scalar_type() != torch::kLong && index.scalar_type() != torch::kInt)) {
    fail("Dataset::select", fmt::format("tensor 'index': expected int64 [B], got {}", describe_tensor(index)));
  }
  torch::Tensor idx = index.to(torch::kLong).contiguous();
  if (idx.numel() > 0) {
    const int64_t lo = idx.min().item<int64_t>(), hi = idx.max().item<int64_t>();
    if (lo < 0 || hi >= n) {
      fail("Dataset::select", fmt::format("tensor 'index': expected row numbers in [0, {}), got "
                                          "values in [{}, {}]",
                                          n, lo, hi));
    }
  }
  Dataset out;
  out.modalities = modalities;
  for (const auto& m : modalities) out.inputs[m] = inputs.at(m).index_select(0, idx).contiguous();
  out.labels = labels.index_select(0, idx).contiguous();
  return out;
}

void Dataset::validate(const std::string& where) const {
  if (!labels.defined()) {
    fail(where, fmt::format("key '{}': expected an int64 [N] tensor of class labels, got none", kLabelKey));
  }
  if (labels.scalar_type() != torch::kLong || labels.dim() != 1) {
    fail(where, fmt::format("tensor '{}': expected int64 [N], got {}", kLabelKey, describe_tensor(labels)));
  }
  const int64_t n = labels.size(0);
  std::set<std::string> seen;
  for (const auto& m : modalities) {
    if (m == kLabelKey) {
      fail(where, fmt::format("key '{}': expected a modality name other than '{}', got a "
                              "modality of that name",
                              m, kLabelKey));
    }
    if (!seen.insert(m).second) {
      fail(where, fmt::format("key '{}': expected each modality once, got it twice", m));
    }
    auto it = inputs.find(m);
    if (it == inputs.end() || !it->second.defined()) {
      fail(where, fmt::format("key '{}': expected a float32 [N, D] tensor, got none", m));
    }
    const auto& t = it->second;
    if (t.scalar_type() != torch::kFloat || t.dim() != 2 || t.size(0) != n) {
      fail(where, fmt::format("tensor '{}': expected float32 [N, D] with N = {} (the rows of "
                              "'{}'), got {}",
                              m, n, kLabelKey, describe_tensor(t)));
    }
    torch::Tensor bad = torch::logical_not(torch::isfinite(t)).any(1);
    if (bad.any().item<bool>()) {
      const int64_t row = bad.nonzero()[0][0].item<int64_t>();
      const int64_t count = torch::logical_not(torch::isfinite(t)).sum().item<int64_t>();
      const bool nan = torch::isnan(t[row]).any().item<bool>();
      fail(where, fmt::format("tensor '{}': expected finite values, got {} in row {} ({} "
                              "non-finite value{} in all)",
                              m, nan ? "NaN" : "Inf", row, count, count == 1 ? "" : "s"));
    }
  }
  for (const auto& [name, t] : inputs) {
    if (!seen.count(name)) {
      fail(where, fmt::format("key '{}': expected only the listed modalities ({}), got this "
                              "extra tensor",
                              name, join(modalities)));
    }
  }
  if (n > 0) {
    if (labels.min().item<int64_t>() < 0) {
      const int64_t row = (labels < 0).nonzero()[0][0].item<int64_t>();
      fail(where, fmt::format("tensor '{}': expected class labels >= 0, got {} in row {}", kLabelKey,
                              labels[row].item<int64_t>(), row));
    }
    if (labels.max().item<int64_t>() >= kMaxClasses) {
      const int64_t row = (labels >= kMaxClasses).nonzero()[0][0].item<int64_t>();
      fail(where, fmt::format("tensor '{}': expected class labels < {} (one classifier component per class), "
                              "got {} in row {}: a corrupted file?",
                              kLabelKey, kMaxClasses, labels[row].item<int64_t>(), row));
    }
  }
}

void save_dataset(const Dataset& ds, const std::string& path) {
  ds.validate(path);
  if (ds.size() == 0) {
    fail(path, "expected a data set with at least one row to store, got 0 rows");
  }
  namespace fs = std::filesystem;
  const fs::path parent = fs::path(path).parent_path();
  std::error_code ec;
  if (!parent.empty() && !fs::is_directory(parent, ec)) {
    fail(path, fmt::format("expected an existing folder '{}' to write the data set into, got {}", parent.string(),
                           fs::exists(parent, ec) ? "a file" : "no such folder"));
  }

  c10::Dict<std::string, at::Tensor> dict;
  for (const auto& m : ds.modalities) {
    torch::Tensor t = ds.inputs.at(m).contiguous();
    // A view would drag its whole storage into the file.
    if (t.storage_offset() != 0 || t.storage().nbytes() != t.nbytes()) t = t.clone();
    dict.insert(m, t);
  }
  torch::Tensor labels = ds.labels.contiguous();
  if (labels.storage_offset() != 0 || labels.storage().nbytes() != labels.nbytes()) {
    labels = labels.clone();
  }
  dict.insert(kLabelKey, labels);
  const std::vector<char> bytes = torch::pickle_save(c10::IValue(dict));

  write_file_atomic(path, std::string(bytes.begin(), bytes.end()));
}

Dataset load_dataset(const std::string& path, const DatasetSchema& schema) {
  const TorchFile file = read_torch_file(path, "data set");
  c10::IValue value;
  {
    const ReadBuffers read;  // the size of each record LibTorch reads, for the check below
    try {
      value = torch::pickle_load(std::vector<char>(file.bytes.begin(), file.bytes.end()));
    } catch (const std::exception& e) {
      std::string why = e.what();
      why = why.substr(0, why.find('\n'));  // c10::Error appends a C++ backtrace
      fail(path, fmt::format("not a readable data set file: expected torch::pickle_save / torch.save "
                             "bytes of a dict of tensors ({} bytes read), got: {}",
                             file.bytes.size(), why));
    }
    check_tensor_storage(value, file.zip.largest_entry, read, path);
  }
  if (!value.isGenericDict()) {
    fail(path, fmt::format("expected a dict of string -> tensor, got a value of type {}", value.tagKind()));
  }

  Dataset ds;
  std::vector<std::string> keys;
  std::map<std::string, torch::Tensor> tensors;
  int64_t position = 0;
  for (const auto& entry : value.toGenericDict()) {
    if (!entry.key().isString()) {
      fail(path, fmt::format("key #{}: expected a string, got a value of type {}", position, entry.key().tagKind()));
    }
    const std::string key = entry.key().toStringRef();
    if (!entry.value().isTensor()) {
      fail(path, fmt::format("key '{}': expected a tensor, got a value of type {}", key, entry.value().tagKind()));
    }
    keys.push_back(key);
    tensors[key] = entry.value().toTensor();
    ++position;
  }
  auto label = tensors.find(kLabelKey);
  if (label == tensors.end()) {
    fail(path, fmt::format("key '{}': expected an int64 [N] tensor of class labels, got no such "
                           "key (keys: {})",
                           kLabelKey, join(keys)));
  }
  ds.labels = label->second.contiguous();
  for (const auto& k : keys) {
    if (k == kLabelKey) continue;
    ds.modalities.push_back(k);
    ds.inputs[k] = tensors[k].contiguous();
  }
  if (!schema.modalities.empty()) {
    std::vector<std::string> ordered;
    for (const auto& [name, size] : schema.modalities) {
      auto it = ds.inputs.find(name);
      if (it == ds.inputs.end()) {
        fail(path, fmt::format("key '{}': expected a float32 [N, {}] tensor (a modality of the "
                               "schema), got no such key (keys: {})",
                               name, size, join(keys)));
      }
      ordered.push_back(name);
    }
    for (const auto& m : ds.modalities) {
      if (std::find(ordered.begin(), ordered.end(), m) == ordered.end()) {
        std::vector<std::string> names;
        for (const auto& s : schema.modalities) names.push_back(s.first);
        fail(path, fmt::format("key '{}': expected only the schema's modalities ({}), got this "
                               "extra tensor",
                               m, join(names)));
      }
    }
    ds.modalities = ordered;
  }
  ds.validate(path);
  if (ds.size() == 0) {
    fail(path, fmt::format("tensor '{}': expected at least one row, got 0", kLabelKey));
  }
  for (const auto& [name, size] : schema.modalities) {
    if (ds.inputs.at(name).size(1) != size) {
      fail(path, fmt::format("tensor '{}': expected float32 [N, {}] (the schema), got {}", name, size,
                             describe_tensor(ds.inputs.at(name))));
    }
  }
  return ds;
}

std::pair<Dataset, Dataset> split_dataset(const Dataset& ds, double test_fraction, uint64_t seed) {
  if (!(test_fraction >= 0.0 && test_fraction <= 1.0)) {
    fail("split_dataset", fmt::format("test_fraction: expected a number in [0, 1], got {}", test_fraction));
  }
  ds.validate("split_dataset");
  const int64_t n = ds.size();
  int64_t n_test = static_cast<int64_t>(std::llround(static_cast<double>(n) * test_fraction));
  if (test_fraction > 0.0 && n > 0) n_test = std::max<int64_t>(n_test, 1);
  n_test = std::min(n_test, n);
  at::Generator gen = at::make_generator<at::CPUGeneratorImpl>(seed);
  const torch::Tensor perm = torch::randperm(n, gen, torch::kLong);
  return {ds.select(perm.slice(0, n_test)), ds.select(perm.slice(0, 0, n_test))};
}

}  // namespace m2as::data
