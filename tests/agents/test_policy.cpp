// Tests of agents/src/policy.cpp: `random` is uniform over the valid actions and `dqn` is the
// masked greedy action of its network (docs/design.md#baselines).
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <memory>

#include "m2as/agents/policy.h"
#include "m2as/torch_modules/multi_head_dqn.h"
#include "torch_util.h"

using namespace m2as;
using namespace m2as::agents;
using m2as::testing::generator;

namespace {
class Policies : public m2as::testing::OneThread {};
}  // namespace

TEST_F(Policies, RandomIsUniformOverValidActionsAndDqnIsTheMaskedGreedyAction) {
  RandomPolicy random(3);
  std::unique_ptr<Policy> policy = std::make_unique<RandomPolicy>(3);
  EXPECT_EQ(policy->name(), "random");
  auto mask = torch::tensor({{false, true, true, false, true}, {true, false, false, false, false}});
  mask = mask.repeat({6000, 1});
  PolicyInput in{torch::zeros({12000, 12}), torch::zeros({12000}, torch::kLong), mask};
  auto a = policy->act(Decision{in}).view({6000, 2});
  EXPECT_TRUE(torch::equal(a.select(1, 1), torch::zeros({6000}, torch::kLong)));
  auto counts = torch::bincount(a.select(1, 0), {}, 5);
  EXPECT_EQ(counts[0].item<int64_t>() + counts[3].item<int64_t>(), 0);
  for (int k : {1, 2, 4}) EXPECT_NEAR(counts[k].item<int64_t>(), 2000, 200) << k;

  torch::manual_seed(4);
  torch_modules::MultiHeadDQN net(torch_modules::MultiHeadDQNOptions(12, 5, 3));
  DQNPolicy dqn(net);
  EXPECT_EQ(dqn.name(), "dqn");
  auto gen = generator(5);
  auto m = at::rand({50, 5}, gen) < 0.5;
  m.select(1, 4).fill_(true);
  PolicyInput input{at::randn({50, 12}, gen), at::randint(3, {50}, gen, torch::kLong), m};
  auto q = net->forward(input.state, input.head).detach();
  auto chosen = dqn.act(input);
  for (int64_t b = 0; b < 50; ++b) {
    int64_t best = -1;
    for (int64_t k = 0; k < 5; ++k)
      if (m[b][k].item<bool>() && (best < 0 || q[b][k].item<float>() > q[b][best].item<float>())) best = k;
    EXPECT_EQ(chosen[b].item<int64_t>(), best) << "row " << b;
  }
}
