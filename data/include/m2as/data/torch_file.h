// Reading LibTorch files that users hand over (data sets, checkpoints; docs/design.md#reliability):
// the bytes are read whole and their zip container checked (core/zip_archive.h) before LibTorch
// parses them, and every tensor LibTorch returns is checked against its storage before any
// operation touches it (LibTorch 1.13 rebuilds a tensor with whatever sizes the file claims).
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <string>
#include <unordered_map>

#include "m2as/core/zip_archive.h"

namespace m2as::data {

/// An exception's message for a one-line error: LibTorch's without its backtrace, the first
/// line only, at most `max_chars` characters.
std::string error_text(const std::exception& e, size_t max_chars = 300);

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

/// Records the size of every CPU buffer that LibTorch allocates on this thread while it lives.
/// LibTorch reads each stored record of a file into one such buffer, but gives the tensor's storage
/// the size that the pickle claims (LibTorch 1.13), so a tensor can only be checked against the
/// bytes really behind it by knowing its buffer's size. Construct it before LibTorch parses the
/// file; one reader at a time in the process (others wait), nesting allowed.
class ReadBuffers {
 public:
  ReadBuffers();
  ~ReadBuffers();
  ReadBuffers(const ReadBuffers&) = delete;
  ReadBuffers& operator=(const ReadBuffers&) = delete;
  /// The size of the buffer allocated at `data` while this lived, or -1 if none was.
  int64_t size_at(const void* data) const;
  /// False if another CPU allocator of a higher priority kept LibTorch from using the recording one.
  bool recording() const { return recording_; }

 private:
  friend class RecordingAllocator;
  std::unordered_map<const void*, uint64_t> sizes_;
  ReadBuffers* outer_ = nullptr;
  bool recording_ = false;
};

/// Throws m2as::Error naming `where` unless every tensor reachable from `value` (through lists,
/// tuples, dicts and objects) has non-negative strides and lies inside its storage, every storage
/// holds at most `max_storage_bytes` (the file's largest entry) and lies inside the buffer that
/// LibTorch read it into (recorded by `read`).
void check_tensor_storage(const c10::IValue& value, uint64_t max_storage_bytes, const ReadBuffers& read,
                          const std::string& where);

/// The same for every attribute of an archive read with InputArchive::load_from.
void check_archive_storage(torch::serialize::InputArchive& archive, uint64_t max_storage_bytes, const ReadBuffers& read,
                           const std::string& where);

}  // namespace m2as::data
