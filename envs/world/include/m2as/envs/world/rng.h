// The one source of randomness of envs/ (docs/design.md#reproducibility: everything random is
// drawn from the episode's seed, streams derived with m2as::derive_seed): a std::mt19937_64 with hand-written uniform /
// normal helpers on its raw 64-bit output, so the same seed gives the same world on every platform and standard library
// (the std::*_distribution classes are implementation defined).
#pragma once

#include <cmath>
#include <cstdint>
#include <random>

#include "m2as/core/random.h"

namespace m2as::envs {

class Rng {
 public:
  explicit Rng(uint64_t seed) : engine_(seed) {}

  /// The raw 64-bit output of the engine.
  uint64_t next() { return engine_(); }
  /// Uniform in [0, 1), 53 random bits.
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  /// Uniform in [a, b).
  double uniform(double a, double b) { return a + (b - a) * uniform(); }
  /// Uniform integer in [0, n) for n >= 1, unbiased (rejection of the top remainder).
  uint64_t uniform_int(uint64_t n) {
    if (n <= 1) return 0;
    const uint64_t limit = UINT64_MAX - UINT64_MAX % n;
    uint64_t x;
    do {
      x = engine_();
    } while (x >= limit);
    return x % n;
  }
  /// Standard normal by Box–Muller (two uniforms per call, the second value is not cached, so
  /// the number of engine draws per call is fixed).
  double normal() {
    const double u1 = 1.0 - uniform();  // (0, 1]
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }
  double normal(double mean, double sd) { return mean + sd * normal(); }

  std::mt19937_64& engine() { return engine_; }

 private:
  std::mt19937_64 engine_;
};

}  // namespace m2as::envs
