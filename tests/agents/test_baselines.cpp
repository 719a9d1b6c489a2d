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
  // stop: NOP (slot I = 3) on every row, whatever is valid or unseen.
  EXPECT_TRUE(torch::equal(StopPolicy().act(d), torch::tensor({3, 3, 3}, torch::kLong)));
  EXPECT_EQ(StopPolicy().name(), "stop");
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

TEST_F(Baselines, TourTakesTheCandidateThatStartsTheShortestRoute) {
  auto mask = torch::tensor({{true, true, true, true}, {true, false, true, true}, {false, false, false, true}});
  Decision d{PolicyInput{torch::zeros({3, 6}), torch::zeros({3}, torch::kLong), mask}};
  // Row 0: slot 1 starts the shortest route although slot 0 is nearer; row 1: the shortest (slot 1) is masked.
  d.candidates.tour = torch::tensor({{2.0f, 1.5f, 3.0f}, {2.5f, 1.0f, 2.0f}, {0.f, 0.f, 0.f}});
  TourPolicy tour;
  EXPECT_EQ(tour.name(), "tour");
  EXPECT_TRUE(torch::equal(tour.act(d), torch::tensor({1, 2, 3}, torch::kLong)));  // row 2: only NOP is left
  EXPECT_TRUE(tour.needs().tour);
  EXPECT_FALSE(tour.needs().privileged || tour.needs().belief_gain);
  EXPECT_THROW(tour.act(Decision{d.input}), Error);
}

TEST_F(Baselines, GreedyStopTakesNOPWhenNoCandidatePaysForTheDrive) {
  auto mask = torch::tensor({{true, true, true, true}, {true, true, true, true}, {true, true, false, true}});
  Decision d{PolicyInput{torch::zeros({3, 6}), torch::zeros({3}, torch::kLong), mask}};
  d.candidates.distance = torch::tensor({{0.1f, 0.5f, 0.9f}, {0.5f, 0.6f, 0.7f}, {0.2f, 0.3f, 0.1f}});
  d.candidates.belief_gain = torch::tensor({{0.2f, 0.9f, 0.1f}, {0.3f, 0.4f, 0.45f}, {0.2f, 0.1f, 0.9f}});
  // λ_d = 0.7, scale 1. Row 0: rewards 0.13, 0.55, −0.53 → slot 1. Row 1: −0.05, −0.02, −0.04 → NOP, where
  // `greedy` (its gains all above the 0.1 threshold) drives to slot 1. Row 2: 0.06, −0.11 and the masked 0.83 → 0.
  GreedyPolicy stop(OraclePolicy::paying(1.0, 0.7));
  EXPECT_EQ(stop.name(), "greedy_stop");
  EXPECT_TRUE(torch::equal(stop.act(d), torch::tensor({1, 3, 0}, torch::kLong)));
  EXPECT_TRUE(torch::equal(GreedyPolicy(0.1, 0.7).act(d), torch::tensor({1, 1, 0}, torch::kLong)));
  // The reward scale counts: at scale 2 row 1 pays (0.6 − 0.35 = 0.25, 0.8 − 0.42 = 0.38, 0.9 − 0.49 = 0.41).
  EXPECT_TRUE(
      torch::equal(GreedyPolicy(OraclePolicy::paying(2.0, 0.7)).act(d), torch::tensor({1, 2, 0}, torch::kLong)));
  EXPECT_TRUE(stop.needs().candidates && stop.needs().belief_gain);
  EXPECT_FALSE(stop.needs().privileged);
}

TEST_F(Baselines, LookaheadDrivesWhereARouteOfPoIsPaysAndDepthOneIsGreedyStop) {
  auto mask = torch::tensor({{true, true, true, true}, {true, true, true, true}, {true, true, false, true}});
  Decision d{PolicyInput{torch::zeros({3, 6}), torch::zeros({3}, torch::kLong), mask}};
  d.candidates.distance = torch::tensor({{0.5f, 0.55f, 0.9f}, {0.1f, 0.9f, 0.9f}, {0.2f, 0.3f, 0.1f}});
  d.candidates.belief_gain = torch::tensor({{0.3f, 0.3f, 0.1f}, {0.2f, 0.5f, 0.5f}, {0.2f, 0.1f, 0.9f}});
  d.candidates.legs = torch::full({3, 3, 3}, 0.5f);
  // Row 0: slots 0 and 1 lie 0.05 apart; row 1: slots 1 and 2 lie 0.01 apart, 0.9 from slot 0; row 2: all 0.1 apart.
  d.candidates.legs[0][0][1] = d.candidates.legs[0][1][0] = 0.05f;
  d.candidates.legs[1].fill_(0.9f);
  d.candidates.legs[1][1][2] = d.candidates.legs[1][2][1] = 0.01f;
  d.candidates.legs[2].fill_(0.1f);
  // λ_d = 0.7, scale 1. Row 0: alone every slot loses (−0.05, −0.085, −0.53): NOP; 0 → 1 pays −0.05 + 0.3 − 0.035 =
  // 0.215. Row 1: alone slot 0 pays 0.13; 1 → 2 pays −0.13 + 0.5 − 0.007 = 0.363; 0 → 1 → 2 pays 0.13 − 0.13 + 0.493
  // = 0.493. Row 2: the masked 0.9 is never planned; 0 → 1 pays 0.06 + 0.1 − 0.07 = 0.09, more than 1 → 0 (0.02).
  const std::vector<std::vector<int64_t>> want{{3, 0, 0}, {0, 1, 0}, {0, 0, 0}};
  for (int depth = 1; depth <= 3; ++depth) {
    LookaheadPolicy plan(depth, 1.0, 0.7);
    EXPECT_TRUE(torch::equal(plan.act(d), torch::tensor(want[depth - 1], torch::kLong))) << "depth " << depth;
  }
  EXPECT_TRUE(torch::equal(LookaheadPolicy(1, 1.0, 0.7).act(d), GreedyPolicy(OraclePolicy::paying(1.0, 0.7)).act(d)));
  const auto needs = LookaheadPolicy(3, 1.0, 0.7).needs();
  EXPECT_TRUE(needs.candidates && needs.belief_gain && needs.legs);
  EXPECT_FALSE(needs.privileged);
  EXPECT_THROW(LookaheadPolicy(0, 1.0, 0.7), Error);
  d.candidates.legs = torch::Tensor();
  EXPECT_THROW(LookaheadPolicy(2, 1.0, 0.7).act(d), Error);  // the routes need the legs
}
