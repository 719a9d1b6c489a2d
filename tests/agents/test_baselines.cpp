// Tests of agents/src/baselines.cpp, the baselines of docs/design.md#baselines decided by hand: sweep,
// nearest, oracle, greedy and clairvoyant, and the inputs each needs.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "m2as/agents/baselines.h"
#include "m2as/agents/policy.h"
#include "m2as/core/error.h"
#include "torch_util.h"

using namespace m2as;
using namespace m2as::agents;

namespace {
class Baselines : public m2as::testing::OneThread {};
}  // namespace

TEST_F(Baselines, DecideByHand) {
  // Three robots, I = 3 candidates (+ NOP); row 1 has only two candidates.
  auto mask = torch::tensor({{true, true, true, true}, {true, true, false, true}, {true, true, true, true}});
  Decision d{PolicyInput{torch::zeros({3, 6}), torch::zeros({3}, torch::kLong), mask}};
  d.candidates.visits = torch::tensor({{1, 0, 0}, {3, 3, 0}, {0, 2, 0}}, torch::kLong);
  d.candidates.distance = torch::tensor({{0.1f, 0.2f, 0.3f}, {0.1f, 0.4f, 0.f}, {0.1f, 0.2f, 0.5f}});
  d.candidates.belief_gain = torch::tensor({{0.9f, 0.1f, 0.1f}, {0.5f, 0.6f, -1.f}, {0.01f, 0.02f, 0.0f}});
  PrivilegedInfo privileged;
  privileged.expected_gain = torch::tensor({{0.5f, 0.6f, 0.85f}, {0.05f, 0.02f, -1.f}, {0.3f, 0.25f, 0.2f}});
  privileged.needed = torch::tensor({{false, true, true}, {false, false, true}, {true, false, false}});
  d.privileged = &privileged;
  // sweep: always the nearest; nearest: the nearest no robot has seen, NOP when none.
  EXPECT_TRUE(torch::equal(SweepPolicy().act(d), torch::tensor({0, 0, 0}, torch::kLong)));
  EXPECT_TRUE(torch::equal(NearestPolicy().act(d), torch::tensor({1, 3, 0}, torch::kLong)));
  // oracle on the privileged gains: argmax; NOP where no gain exceeds the threshold 0.1.
  EXPECT_TRUE(torch::equal(OraclePolicy(0.1).act(d), torch::tensor({2, 3, 0}, torch::kLong)));
  // With λ_d = 2: 0.5 − 0.2 = 0.3 beats 0.6 − 0.4 = 0.2 and 0.85 − 0.6 = 0.25.
  EXPECT_TRUE(torch::equal(OraclePolicy(0.1, 2.0).act(d), torch::tensor({0, 3, 0}, torch::kLong)));
  // greedy: the same rule on the belief gains, and a policy of its own name.
  GreedyPolicy greedy(0.1);
  EXPECT_EQ(greedy.name(), "greedy");
  EXPECT_TRUE(torch::equal(greedy.act(d), torch::tensor({0, 1, 3}, torch::kLong)));
  EXPECT_TRUE(torch::equal(GreedyPolicy(0.1, 1.0).act(d), torch::tensor({0, 0, 3}, torch::kLong)));
  // clairvoyant: the nearest candidate its modality is needed for; NOP when none.
  ClairvoyantPolicy clairvoyant;
  EXPECT_EQ(clairvoyant.name(), "clairvoyant");
  EXPECT_TRUE(torch::equal(clairvoyant.act(d), torch::tensor({1, 3, 0}, torch::kLong)));  // row 1: slot 2 masked
  // Each needs its own field, and says so in needs().
  Decision bare{d.input};
  EXPECT_THROW(GreedyPolicy(0.1).act(bare), Error);
  EXPECT_THROW(OraclePolicy(0.1).act(bare), Error);
  EXPECT_THROW(NearestPolicy().act(bare), Error);
  EXPECT_THROW(ClairvoyantPolicy().act(bare), Error);
  EXPECT_TRUE(GreedyPolicy(0.1).needs().belief_gain);
  EXPECT_FALSE(GreedyPolicy(0.1).needs().privileged);
  EXPECT_FALSE(GreedyPolicy(0.1).needs().candidates);
  EXPECT_TRUE(GreedyPolicy(0.1, 1.0).needs().candidates);  // the travel cost reads the distances
  EXPECT_TRUE(OraclePolicy(0.1).needs().privileged);
  EXPECT_TRUE(ClairvoyantPolicy().needs().privileged);
  EXPECT_TRUE(NearestPolicy().needs().candidates);
  EXPECT_FALSE(SweepPolicy().needs().privileged || SweepPolicy().needs().candidates ||
               SweepPolicy().needs().belief_gain);
}
