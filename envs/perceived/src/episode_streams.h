// The random streams of a perceived-environment episode beside the world's own (docs/design.md#reproducibility),
// shared by perceived_env.cpp (the observations of a step) and expected_gains.cpp (the simulated ones).
#pragma once

#include <cstdint>

#include "m2as/core/random.h"

namespace m2as::envs::streams {

// The streams beside the world's own (map 0, objects 1, robots 2 of the episode seed, world.cpp),
// each named by a path of indices under the episode's seed, so that no two collide whatever the
// number of objects, robots or steps.
enum Stream : uint64_t { kObservationNoise = 7, kPrivilegedGains = 1000, kBeliefGains = 5000, kLatticeShift = 9000 };
// expected_reward's set of belief-gain draws: not the evaluator's (0, and its check 3) nor the greedy policy's (1).
constexpr uint64_t kRewardDraws = 2;

// The simulated draws of `kind` at joint step `step` for robot `robot` and object `object`;
// `draws` != 0 names an independent set of them (the policy's own, docs/design.md#expected-gains).
inline uint64_t gain_stream(uint64_t seed, Stream kind, int step, int robot, int object, uint64_t draws) {
  uint64_t s = derive_seed(
      derive_seed(derive_seed(derive_seed(seed, kind), static_cast<uint64_t>(step)), static_cast<uint64_t>(robot)),
      static_cast<uint64_t>(object));
  return draws == 0 ? s : derive_seed(s, draws);
}

}  // namespace m2as::envs::streams
