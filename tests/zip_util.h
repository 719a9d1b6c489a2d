// Zip archives for the tests and the fuzz harnesses: CRC-32s recomputed after a deliberate edit.
#pragma once

#include <zlib.h>

#include <cstdint>
#include <string>

namespace m2as::testing {

/// The input with the CRC-32 of every zip entry it can find recomputed (central directory and
/// local header). The loaders refuse any entry whose CRC does not match, so most mutations of a
/// LibTorch file stop at the container check; the repaired copy carries an edit or a mutation on
/// to LibTorch's unpickler and to our checks of what it returns. Walks with every read bounded.
inline std::string repair_zip_crcs(std::string bytes) {
  auto u = [&](size_t at, int n) -> uint64_t {
    uint64_t v = 0;
    for (int i = n - 1; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(bytes[at + i]);
    return v;
  };
  auto put32 = [&](size_t at, uint32_t v) {
    for (int i = 0; i < 4; ++i) bytes[at + i] = static_cast<char>((v >> (8 * i)) & 0xff);
  };
  const size_t n = bytes.size();
  for (size_t pos = 0; pos + 46 <= n; ++pos) {  // every central directory header, wherever it is
    if (u(pos, 4) != 0x02014b50) continue;
    const uint64_t size = u(pos + 20, 4), local = u(pos + 42, 4);
    if (local + 30 > n || u(local, 4) != 0x04034b50) continue;
    const uint64_t start = local + 30 + u(local + 26, 2) + u(local + 28, 2);
    if (start > n || size > n - start) continue;
    const uint32_t crc = static_cast<uint32_t>(
        ::crc32(::crc32(0L, Z_NULL, 0), reinterpret_cast<const Bytef*>(bytes.data() + start), static_cast<uInt>(size)));
    put32(pos + 16, crc);
    put32(local + 14, crc);
  }
  return bytes;
}

}  // namespace m2as::testing
