// Seeded random streams (docs/design.md#reproducibility): every random draw of m2as comes from a
// run's seed through independent streams derived with splitmix64, so that adding a draw in one
// place never shifts the draws of another.
#pragma once

#include <cstdint>

namespace m2as {

/// The splitmix64 finaliser of x + φ·2^64 (Steele et al., OOPSLA 2014): a bijection of the 64-bit
/// integers whose outputs look independent for consecutive inputs.
constexpr uint64_t splitmix64(uint64_t x) {
  uint64_t z = x + 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

/// The seed of stream `stream` of `seed`: splitmix64(seed + φ·2^64 · stream). Nested calls
/// (derive_seed(derive_seed(seed, a), b)) name a stream by a path of indices.
constexpr uint64_t derive_seed(uint64_t seed, uint64_t stream) {
  return splitmix64(seed + 0x9E3779B97F4A7C15ull * stream);
}

}  // namespace m2as
