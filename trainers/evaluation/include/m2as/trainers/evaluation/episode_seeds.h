// Which episodes train and which evaluate (docs/design.md#reproducibility): every episode is a
// seed; training plays seeds below kFirstEvaluationSeed, evaluations play seeds from it on, so a
// policy is never evaluated on an episode it was trained on.
#pragma once

#include <cstdint>

namespace m2as::trainers {

/// The first evaluation seed, 10^9: training seeds lie below it.
inline constexpr uint64_t kFirstEvaluationSeed = 1000000000ull;

/// The seed of training world `world` (of `worlds` per round, all processes) in round `round` of
/// a run of seed `seed`: a derived stream folded below kFirstEvaluationSeed.
uint64_t training_episode_seed(uint64_t seed, int64_t round, int world, int worlds);

}  // namespace m2as::trainers
