// Reading LibTorch files that users hand over (data sets, checkpoints; docs/design.md#reliability):
// the bytes are read whole and their zip container checked (core/zip_archive.h) before LibTorch
// parses them, and every tensor LibTorch returns is checked against its storage before any
// operation touches it (LibTorch 1.13 rebuilds a tensor with whatever sizes the file claims).
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <string>

#include "m2as/core/zip_archive.h"

namespace m2as::data {

/// A LibTorch file read whole, with what its container check found.
struct TorchFile {
  std::string bytes;
  ZipSummary zip;
};

/// Reads `path` (a `kind` such as "data set" or "checkpoint", for messages) and checks its
/// container. m2as::Error naming the file for a missing file, a folder, a read error, an empty,
/// truncated or corrupted file.
TorchFile read_torch_file(const std::string& path, const std::string& kind);

/// The container check of bytes already in memory (a broadcast checkpoint, a nested archive);
/// messages read "`name`: not a readable `kind` file: <what is wrong> (<size> bytes)".
ZipSummary check_torch_bytes(const std::string& bytes, const std::string& name, const std::string& kind);

/// Throws m2as::Error naming `where` unless every tensor reachable from `value` (through lists,
/// tuples, dicts and objects) has non-negative strides, lies inside its storage, and has a
/// storage of at most `max_storage_bytes` (the file's largest entry).
void check_tensor_storage(const c10::IValue& value, uint64_t max_storage_bytes, const std::string& where);

/// The same for every attribute of an archive read with InputArchive::load_from.
void check_archive_storage(torch::serialize::InputArchive& archive, uint64_t max_storage_bytes,
                           const std::string& where);

}  // namespace m2as::data
