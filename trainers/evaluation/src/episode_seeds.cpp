// Training, validation and test seeds apart (docs/design.md#episode-blocks).
#include "m2as/trainers/evaluation/episode_seeds.h"

#include <algorithm>

#include "m2as/core/random.h"

namespace m2as {
template <>
const EnumNames<trainers::EvaluationSplit>& enum_names<trainers::EvaluationSplit>() {
  static const EnumNames<trainers::EvaluationSplit> n{{trainers::EvaluationSplit::kValidation, "validation"},
                                                      {trainers::EvaluationSplit::kTest, "test"}};
  return n;
}
}  // namespace m2as

namespace m2as::trainers {

uint64_t first_seed(EvaluationSplit split) {
  return split == EvaluationSplit::kTest ? kFirstTestSeed : kFirstValidationSeed;
}

std::string seed_block(uint64_t seed) {
  return seed < kFirstEvaluationSeed ? "training" : seed < kFirstTestSeed ? "validation" : "test";
}

std::string episodes_block(uint64_t first_seed, int64_t episodes) {
  const auto first = seed_block(first_seed);
  return seed_block(first_seed + static_cast<uint64_t>(std::max<int64_t>(episodes, 1) - 1)) == first ? first : "mixed";
}

uint64_t training_episode_seed(uint64_t seed, int64_t round, int world, int worlds) {
  return derive_seed(seed, static_cast<uint64_t>(round * worlds + world)) % kFirstEvaluationSeed;
}

}  // namespace m2as::trainers
