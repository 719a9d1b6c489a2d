// Slot-permutation augmentation of the replay (docs/design.md#replay): the decision problem is
// symmetric under reorderings of a robot's candidate slots (each candidate's distance is in the
// state), so training can store reordered copies of its transitions.
#pragma once

#include <cstdint>

#include "m2as/agents/transitions.h"
#include "m2as/envs/perceived/perceived_env.h"

namespace m2as::trainers {

/// `copies` reorderings of the candidate slots of every transition of `t`: state and next state
/// get a random permutation per row each, the action and the next mask follow. Drawn from `seed`
/// alone, so a resumed run makes the same ones.
agents::Transitions permuted_copies(const envs::PerceivedEnv& env, const agents::Transitions& t, int64_t copies,
                                    uint64_t seed);

}  // namespace m2as::trainers
