// Tests of trainers/evaluation/src/episode_seeds.cpp, training and evaluation episodes apart
// (docs/design.md#reproducibility): every training seed lies below kFirstEvaluationSeed, where
// evaluations start, and is the run's derived stream of its round and world.
#include <gtest/gtest.h>

#include <set>

#include "m2as/core/random.h"
#include "m2as/trainers/evaluation/episode_seeds.h"
#include "m2as/trainers/evaluation/policy_evaluation.h"

using namespace m2as;
using namespace m2as::trainers;

TEST(EpisodeSeeds, TrainingSeedsLieBelowTheFirstEvaluationSeedAndDiffer) {
  EXPECT_EQ(kFirstEvaluationSeed, 1000000000ull);
  EXPECT_EQ(EvaluationOptions().seed(), kFirstEvaluationSeed);
  std::set<uint64_t> seen;
  for (uint64_t seed : {0ull, 1ull, 7ull, 123456789ull})
    for (int64_t round = 0; round < 50; ++round)
      for (int world = 0; world < 16; ++world) {
        const uint64_t s = training_episode_seed(seed, round, world, 16);
        EXPECT_LT(s, kFirstEvaluationSeed);
        seen.insert(s);
      }
  EXPECT_EQ(seen.size(), 4u * 50 * 16);  // no two episodes of these runs share a seed
}

TEST(EpisodeSeeds, ASeedIsTheRunsStreamOfItsRoundAndWorldFolded) {
  // Round 3, world 5 of 16 of seed 1: stream 3 · 16 + 5 = 53 of seed 1, folded below 10^9. One
  // world of a two-process round (rank 1's world 2 of 2 · 8) is the same stream as a single
  // process's world 10 of 16.
  EXPECT_EQ(training_episode_seed(1, 3, 5, 16), derive_seed(1, 53) % 1000000000ull);
  EXPECT_EQ(training_episode_seed(1, 3, 1 * 8 + 2, 2 * 8), training_episode_seed(1, 3, 10, 16));
}

TEST(EpisodeSeeds, BlocksAreDisjointAndARangeAcrossTwoIsMixed) {
  EXPECT_EQ(seed_block(kFirstValidationSeed - 1), "training");
  EXPECT_EQ(seed_block(kFirstValidationSeed), "validation");
  EXPECT_EQ(seed_block(kFirstTestSeed - 1), "validation");
  EXPECT_EQ(seed_block(kFirstTestSeed), "test");
  EXPECT_EQ(first_seed(EvaluationSplit::kTest), kFirstTestSeed);
  EXPECT_EQ(episodes_block(kFirstValidationSeed, 200), "validation");
  EXPECT_EQ(episodes_block(kFirstTestSeed - 200, 200), "validation");
  EXPECT_EQ(episodes_block(kFirstTestSeed - 200, 201), "mixed");
  EXPECT_EQ(episodes_block(kFirstTestSeed, 200), "test");
}
