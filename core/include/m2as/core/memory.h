// The process's allocator for tensor workloads (docs/design.md#numerics): glibc hands blocks above
// 128 KiB back to the kernel when they are freed and takes them again, page fault by page fault,
// at the next allocation; a training step frees and allocates such blocks (activations of a
// batch) hundreds of times per second.
#pragma once

#include <cstddef>

namespace m2as {

/// Keeps freed memory in the process for reuse: blocks below `mmap_threshold` come from the heap,
/// and the heap is given back to the kernel only when more than `trim_threshold` is free at its
/// top. Call once at the start of a program (the `m2as` command and the benchmarks do; a library
/// never changes it behind its caller). Returns false where the C library has no such setting
/// (not glibc). Measured: the M2VAE step at batch 1024 about 1.4x faster, no effect on the
/// numbers (docs/benchmarks.md#threads).
bool keep_freed_memory(std::size_t mmap_threshold = std::size_t{32} << 20,
                       std::size_t trim_threshold = std::size_t{1} << 30);

}  // namespace m2as
