// The one way m2as writes an output or a checkpoint (docs/design.md#interfaces): into a temporary
// file in the same folder, flushed and fsync'ed, renamed over the target, and the folder fsync'ed,
// so that a crash at any moment leaves either the old file or the new one, never half a file.
#pragma once

#include <functional>
#include <string>

namespace m2as {

/// Writes `path` atomically with `write`, which must create the file whose name it is given
/// (a temporary one beside `path`); any exception from `write` removes the temporary file and
/// propagates (an m2as::Error keeps its message, others are wrapped naming `path`).
void write_atomically(const std::string& path, const std::function<void(const std::string& tmp)>& write);

/// Writes `bytes` to `path` atomically. m2as::Error naming the path and the reason.
void write_file_atomic(const std::string& path, const std::string& bytes);

}  // namespace m2as
