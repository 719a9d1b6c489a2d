// Tests of core/src/memory.cpp, keep_freed_memory: after it, a freed block of a few MiB stays in the
// process (the next one of that size is served from the heap, not mapped from the kernel again).
#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>

#include "m2as/core/memory.h"

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#if defined(__SANITIZE_ADDRESS__)
#define M2AS_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define M2AS_ASAN 1
#endif
#endif

TEST(KeepFreedMemory, BlocksOfAFewMiBComeFromTheHeapAndStayThere) {
#if !defined(__GLIBC__)
  GTEST_SKIP() << "not glibc";
#elif defined(M2AS_ASAN)
  GTEST_SKIP() << "AddressSanitizer replaces glibc's allocator (mallopt does not apply)";
#else
  const std::size_t size = std::size_t{8} << 20;  // above glibc's default mmap threshold (128 KiB)
  ASSERT_TRUE(m2as::keep_freed_memory());
  const auto mapped_before = mallinfo2().hblkhd;
  void* block = std::malloc(size);
  ASSERT_NE(block, nullptr);
  std::memset(block, 1, size);
  EXPECT_EQ(mallinfo2().hblkhd, mapped_before) << "the block was mapped from the kernel";
  std::free(block);
  // Freed, it is still held by the heap (not trimmed: below the 1 GiB trim threshold).
  EXPECT_GE(mallinfo2().fordblks, size);
#endif
}
