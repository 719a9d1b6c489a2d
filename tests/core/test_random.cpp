// Tests of core/include/m2as/core/random.h, the seeded streams of docs/design.md#reproducibility: splitmix64
// gives the reference generator's outputs, derive_seed is splitmix64 of the seed plus φ·2^64 times
// the stream, and the streams named by different index paths differ.
#include <gtest/gtest.h>

#include <cstdint>
#include <set>
#include <vector>

#include "m2as/core/random.h"

namespace {

constexpr uint64_t kPhi = 0x9E3779B97F4A7C15ull;  // φ·2^64, the generator's increment

// The reference generator (Steele et al.; Vigna's splitmix64.c) keeps a state that it advances by
// φ·2^64 before each output: its n-th output from seed s is splitmix64(s + (n − 1)·φ·2^64).
std::vector<uint64_t> reference_outputs(uint64_t seed, int n) {
  std::vector<uint64_t> out;
  for (int i = 0; i < n; ++i, seed += kPhi) out.push_back(m2as::splitmix64(seed));
  return out;
}

}  // namespace

TEST(Seeds, Splitmix64GivesTheReferenceValues) {
  static_assert(m2as::splitmix64(0) == 0xE220A8397B1DCDAFull, "usable at compile time");
  EXPECT_EQ(m2as::splitmix64(0), 0xE220A8397B1DCDAFull);
  // The published outputs of the reference generator seeded with 0 and with 1234567.
  EXPECT_EQ(reference_outputs(0, 3),
            (std::vector<uint64_t>{0xE220A8397B1DCDAFull, 0x6E789E6AA1B965F4ull, 0x06C45D188009454Full}));
  EXPECT_EQ(reference_outputs(1234567, 5),
            (std::vector<uint64_t>{6457827717110365317ull, 3203168211198807973ull, 9817491932198370423ull,
                                   4593380528125082431ull, 16408922859458223821ull}));
}

TEST(Seeds, DeriveSeedIsSplitmix64OfTheSeedPlusPhiTimesTheStream) {
  for (uint64_t seed : {uint64_t{0}, uint64_t{1}, uint64_t{42}, ~uint64_t{0}})
    for (uint64_t k : {uint64_t{0}, uint64_t{1}, uint64_t{2}, uint64_t{63}, uint64_t{64}, uint64_t{1} << 40})
      EXPECT_EQ(m2as::derive_seed(seed, k), m2as::splitmix64(seed + kPhi * k)) << seed << " " << k;
  // Stream k of seed s is the (k + 1)-th output of the reference generator seeded with s.
  EXPECT_EQ(m2as::derive_seed(1234567, 0), 6457827717110365317ull);
  EXPECT_EQ(m2as::derive_seed(1234567, 4), 16408922859458223821ull);
}

TEST(Seeds, NestedPathsGiveDistinctStreams) {
  // Every path (a, b) of a 100 × 100 grid, and every single index, names its own stream; a path
  // and its reverse differ.
  std::set<uint64_t> seen;
  for (uint64_t a = 0; a < 100; ++a) {
    EXPECT_TRUE(seen.insert(m2as::derive_seed(7, a)).second) << a;
    for (uint64_t b = 0; b < 100; ++b)
      EXPECT_TRUE(seen.insert(m2as::derive_seed(m2as::derive_seed(7, a), b)).second) << a << " " << b;
  }
  EXPECT_EQ(seen.size(), 100u + 100u * 100u);
  EXPECT_NE(m2as::derive_seed(m2as::derive_seed(7, 1), 2), m2as::derive_seed(m2as::derive_seed(7, 2), 1));
  // The old k·64 + n scheme collided (stream 1, object 0 = stream 0, object 64); paths do not.
  EXPECT_NE(m2as::derive_seed(m2as::derive_seed(7, 1), 0), m2as::derive_seed(m2as::derive_seed(7, 0), 64));
  // Another seed, other streams.
  EXPECT_NE(m2as::derive_seed(m2as::derive_seed(8, 1), 2), m2as::derive_seed(m2as::derive_seed(7, 1), 2));
}
