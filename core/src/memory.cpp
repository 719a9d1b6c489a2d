// keep_freed_memory: glibc's mallopt (docs/design.md#numerics).
#include "m2as/core/memory.h"

#include <climits>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace m2as {

bool keep_freed_memory(std::size_t mmap_threshold, std::size_t trim_threshold) {
#if defined(__GLIBC__)
  const auto clamp = [](std::size_t v) { return static_cast<int>(v > INT_MAX ? INT_MAX : v); };
  // mallopt returns 1 on success.
  const bool mmap_ok = mallopt(M_MMAP_THRESHOLD, clamp(mmap_threshold)) == 1;
  return mallopt(M_TRIM_THRESHOLD, clamp(trim_threshold)) == 1 && mmap_ok;
#else
  (void)mmap_threshold;
  (void)trim_threshold;
  return false;
#endif
}

}  // namespace m2as
