// Which episodes train, which choose and which report (docs/design.md#episode-blocks): every episode is a seed;
// training plays seeds below kFirstEvaluationSeed; the validation block [10^9, 2·10^9) is what training's
// evaluation, the best checkpoint and an experiment's choices play; the test block from 2·10^9 on is what the
// reported figures play. No policy is evaluated on an episode it was trained on, nor reported on one it was chosen on.
#pragma once

#include <cstdint>
#include <string>

#include "m2as/core/enum_names.h"

namespace m2as::trainers {

/// The first evaluation seed, 10^9: training seeds lie below it. The validation block starts here.
inline constexpr uint64_t kFirstEvaluationSeed = 1000000000ull;
inline constexpr uint64_t kFirstValidationSeed = kFirstEvaluationSeed;
/// The first seed of the test block, 2·10^9: what the README's tables report.
inline constexpr uint64_t kFirstTestSeed = 2000000000ull;

/// The blocks of evaluation seeds.
enum class EvaluationSplit { kValidation, kTest };
/// The first seed of a block.
uint64_t first_seed(EvaluationSplit split);
/// "training", "validation" or "test": the block `seed` lies in.
std::string seed_block(uint64_t seed);
/// The block `episodes` episodes from `first_seed` on lie in, "mixed" when they span two.
std::string episodes_block(uint64_t first_seed, int64_t episodes);

/// The seed of training world `world` (of `worlds` per round, all processes) in round `round` of
/// a run of seed `seed`: a derived stream folded below kFirstEvaluationSeed.
uint64_t training_episode_seed(uint64_t seed, int64_t round, int world, int worlds);

}  // namespace m2as::trainers

namespace m2as {
/// validation, test.
template <>
const EnumNames<trainers::EvaluationSplit>& enum_names<trainers::EvaluationSplit>();
}  // namespace m2as
