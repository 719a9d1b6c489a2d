// Training and evaluation seeds apart (docs/design.md#reproducibility).
#include "m2as/trainers/evaluation/episode_seeds.h"

#include "m2as/core/random.h"

namespace m2as::trainers {

uint64_t training_episode_seed(uint64_t seed, int64_t round, int world, int worlds) {
  return derive_seed(seed, static_cast<uint64_t>(round * worlds + world)) % kFirstEvaluationSeed;
}

}  // namespace m2as::trainers
