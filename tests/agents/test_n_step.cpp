// Tests of agents/src/n_step.cpp, the n-step returns of docs/design.md#dqn: by hand with an episode
// ending midway, a cut-off episode's flush, and many rows at once equal to row by row.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <algorithm>
#include <vector>

#include "agents/transitions_util.h"
#include "m2as/agents/n_step.h"
#include "m2as/agents/transitions.h"
#include "m2as/core/error.h"
#include "torch_util.h"

using namespace m2as;
using namespace m2as::agents;
using m2as::testing::kA;
using m2as::testing::numbered;
using m2as::testing::values;

namespace {
class NStepReturns : public m2as::testing::OneThread {};
}  // namespace

TEST_F(NStepReturns, ThreeStepByHandWithAnEpisodeEndingMidway) {
  const double g = 0.5;
  NStepAccumulator acc(3, g);
  // Steps t = 0..4 with rewards 1..5; the episode ends at t = 4. Then t = 5 of a new episode.
  auto step = [&](int t, bool done) {
    Transitions x = numbered(t, 1);
    x.reward = torch::tensor({float(t + 1)});
    x.done = torch::tensor({done ? 1.f : 0.f});
    return acc.push(x);
  };
  EXPECT_EQ(step(0, false).size(), 0);
  EXPECT_EQ(step(1, false).size(), 0);
  auto r2 = step(2, false);  // completes t = 0
  ASSERT_EQ(r2.size(), 1);
  EXPECT_FLOAT_EQ(r2.reward.item<float>(), 1 + g * 2 + g * g * 3);
  EXPECT_FLOAT_EQ(r2.discount.item<float>(), g * g * g);
  EXPECT_EQ(r2.done.item<float>(), 0.f);
  EXPECT_EQ(r2.state[0][0].item<float>(), 0.f);
  EXPECT_EQ(r2.action.item<int64_t>(), 0);
  EXPECT_EQ(r2.next_state[0][0].item<float>(), 2.5f);  // s_3 = next state of t = 2
  auto r3 = step(3, false);                            // completes t = 1
  ASSERT_EQ(r3.size(), 1);
  EXPECT_FLOAT_EQ(r3.reward.item<float>(), 2 + g * 3 + g * g * 4);
  EXPECT_EQ(r3.next_state[0][0].item<float>(), 3.5f);
  auto r4 = step(4, true);  // terminal: flushes t = 2, 3, 4
  ASSERT_EQ(r4.size(), 3);
  EXPECT_EQ(values(r4.state.select(1, 0)), (std::vector<float>{2, 3, 4}));
  const auto R = values(r4.reward);
  EXPECT_FLOAT_EQ(R[0], 3 + g * 4 + g * g * 5);
  EXPECT_FLOAT_EQ(R[1], 4 + g * 5);
  EXPECT_FLOAT_EQ(R[2], 5);
  EXPECT_EQ(values(r4.discount), (std::vector<float>{0.125f, 0.25f, 0.5f}));
  EXPECT_EQ(values(r4.done), (std::vector<float>{1, 1, 1}));
  EXPECT_EQ(values(r4.next_state.select(1, 0)), (std::vector<float>{4.5f, 4.5f, 4.5f}));
  EXPECT_TRUE(torch::equal(r4.next_mask, numbered(4, 1).next_mask.expand({3, kA})));
  EXPECT_EQ(acc.pending(), 0);
  // A new episode that is cut off (no terminal): flush bootstraps from the last next state.
  EXPECT_EQ(step(5, false).size(), 0);
  auto f = acc.flush();
  ASSERT_EQ(f.size(), 1);
  EXPECT_FLOAT_EQ(f.reward.item<float>(), 6);
  EXPECT_FLOAT_EQ(f.discount.item<float>(), 0.5f);
  EXPECT_EQ(f.done.item<float>(), 0.f);
  EXPECT_EQ(acc.flush().size(), 0);
}

TEST_F(NStepReturns, ConsecutiveRowsAtOnceEqualRowByRow) {
  NStepAccumulator one(2, 0.9), many(2, 0.9);
  auto steps = numbered(0, 7);  // done at t = 4
  std::vector<Transitions> parts;
  for (int t = 0; t < 7; ++t) parts.push_back(one.push(steps.index_select(torch::tensor({int64_t{t}}))));
  auto a = cat(parts), b = many.push(steps);
  ASSERT_EQ(a.size(), 6);  // t = 0..2, t = 3 and 4 flushed by the terminal, t = 5
  EXPECT_TRUE(torch::equal(a.reward, b.reward));
  EXPECT_TRUE(torch::equal(a.state, b.state));
  EXPECT_TRUE(torch::equal(a.discount, b.discount));
  EXPECT_TRUE(torch::equal(a.done, b.done));
  EXPECT_EQ(values(a.state.select(1, 0)), (std::vector<float>{0, 1, 2, 3, 4, 5}));
  EXPECT_FLOAT_EQ(values(a.reward)[0], 0 + 0.9f * 1);
  // n = 1 passes every transition through with discount γ.
  NStepAccumulator single(1, 0.9);
  auto c = single.push(steps);
  EXPECT_EQ(c.size(), 7);
  EXPECT_TRUE(torch::equal(c.reward, steps.reward));
  EXPECT_TRUE(torch::equal(c.next_state, steps.next_state));
  EXPECT_TRUE(torch::allclose(c.discount, torch::full({7}, 0.9)));
}

// The reward head's targets travel with their own first step: an n-step transition from step t
// carries step t's candidate rewards, also when an episode end flushes several at once.
TEST_F(NStepReturns, EachTransitionKeepsItsFirstStepsCandidateRewards) {
  NStepAccumulator acc(3, 0.9);
  std::vector<Transitions> out;
  for (int t = 0; t < 5; ++t) {
    Transitions x = numbered(t, 1);
    x.candidate_reward = torch::full({1, kA}, 10.f * t);
    x.candidate_valid = torch::arange(kA).le(t % kA).unsqueeze(0);
    x.done = torch::tensor({t == 4 ? 1.f : 0.f});
    out.push_back(acc.push(x));
  }
  auto all = cat(out);
  ASSERT_EQ(all.size(), 5);
  for (int64_t i = 0; i < 5; ++i) {
    const int t = static_cast<int>(all.state[i][0].item<float>());  // the row's first step
    EXPECT_EQ(all.candidate_reward[i][0].item<float>(), 10.f * t) << i;
    EXPECT_TRUE(torch::equal(all.candidate_valid[i], torch::arange(kA).le(t % kA))) << i;
  }
  // Steps without them give transitions without them.
  NStepAccumulator plain(2, 0.9);
  auto x = numbered(0, 1);
  x.done = torch::tensor({1.f});
  EXPECT_FALSE(plain.push(x).candidate_reward.defined());
}

// A 1-step curiosity window for numbered transition t: o_t = (t, −t), o_{t+1} = (t + 1, −t − 1), the action t % A,
// valid actions a <= t % A (docs/design.md#curiosity).
static Transitions with_window(int t) {
  Transitions x = numbered(t, 1);
  x.curiosity_obs = torch::tensor({1.f * t, -1.f * t, t + 1.f, -t - 1.f}).view({1, 2, 2});
  x.curiosity_action = torch::tensor({{static_cast<int64_t>(t % kA)}});
  x.curiosity_mask = torch::arange(kA).le(t % kA).view({1, 1, kA});
  return x;
}

TEST_F(NStepReturns, EachRowCarriesTheWindowOfItsStepsPaddedAfterAnEnd) {
  NStepAccumulator acc(3, 0.9);
  std::vector<Transitions> out;
  for (int t = 0; t < 5; ++t) {
    auto x = with_window(t);
    x.done = torch::tensor({t == 4 ? 1.f : 0.f});
    out.push_back(acc.push(x));
  }
  auto all = cat(out);
  ASSERT_EQ(all.size(), 5);
  ASSERT_EQ(all.curiosity_obs.sizes(), (std::vector<int64_t>{5, 4, 2}));
  for (int64_t i = 0; i < 5; ++i) {
    const int t = static_cast<int>(all.state[i][0].item<float>());
    const int m = std::min(3, 5 - t);  // steps the row sums: 3, or what is left before the end
    for (int j = 0; j <= 3; ++j) {
      const float want = j <= m ? static_cast<float>(t + j) : 0.f;  // o_{t+j}, zeros after o_{t+m}
      EXPECT_EQ(all.curiosity_obs[i][j][0].item<float>(), want) << "row " << i << " step " << j;
      if (j == 3) continue;
      EXPECT_EQ(all.curiosity_action[i][j].item<int64_t>(), j < m ? (t + j) % kA : -1) << i << " " << j;
      EXPECT_EQ(all.curiosity_mask[i][j].sum().item<int64_t>(), j < m ? (t + j) % kA + 1 : 0) << i << " " << j;
    }
  }
  // Steps whose window is not 1-step are refused.
  auto bad = with_window(0);
  bad.curiosity_obs = torch::zeros({1, 3, 2});
  bad.curiosity_action = torch::zeros({1, 2}, torch::kLong);
  EXPECT_THROW(acc.push(bad), Error);
}
