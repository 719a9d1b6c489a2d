// Tests of agents/src/policy_registry.cpp: every policy name is made, only the privileged baselines
// ask for privileged data, `random` is seeded from the context, unknown names are refused.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <string>
#include <vector>

#include "m2as/agents/policy.h"
#include "m2as/agents/policy_registry.h"
#include "m2as/torch_modules/multi_head_dqn.h"
#include "test_util.h"
#include "torch_util.h"

using namespace m2as;
using namespace m2as::agents;

namespace {
class PolicyRegistry : public m2as::testing::OneThread {};
}  // namespace

TEST_F(PolicyRegistry, MakesEveryNameAndOnlyPrivilegedBaselinesAskForPrivilegedData) {
  const std::vector<std::string> expected{"dqn",    "random", "nearest",     "stop",      "sweep",      "tour",
                                          "oracle", "greedy", "greedy_stop", "lookahead", "clairvoyant"};
  EXPECT_EQ(policy_names(), expected);
  EXPECT_EQ(policy_names_text(),
            "dqn, random, nearest, stop, sweep, tour, oracle, greedy, greedy_stop, lookahead, clairvoyant");
  torch::manual_seed(3);
  const auto context = PolicyContext()
                           .network(torch_modules::MultiHeadDQN(torch_modules::MultiHeadDQNOptions(6, 4, 1)))
                           .seed(5)
                           .threshold(0.2);
  for (const auto& name : expected) {
    auto p = make_policy(name, context);
    EXPECT_EQ(p->name(), name);
    EXPECT_EQ(p->needs().privileged, name == "oracle" || name == "clairvoyant") << name;
  }
  // The learnt policy asks for nothing beyond its PolicyInput.
  const auto needs = make_policy("dqn", context)->needs();
  EXPECT_FALSE(needs.candidates || needs.belief_gain || needs.privileged);
  // `random` is seeded from the context: the same seed, the same actions.
  Decision d{PolicyInput{torch::zeros({64, 6}), torch::zeros({64}, torch::kLong), torch::ones({64, 4}, torch::kBool)}};
  EXPECT_TRUE(torch::equal(make_policy("random", context)->act(d), make_policy("random", context)->act(d)));
  EXPECT_FALSE(
      torch::equal(make_policy("random", context)->act(d), make_policy("random", PolicyContext().seed(6))->act(d)));
  const auto unknown = m2as::testing::error_of([&] { make_policy("greedyy", context); });
  EXPECT_NE(unknown.find("unknown policy 'greedyy'"), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("clairvoyant"), std::string::npos) << unknown;
  EXPECT_NE(m2as::testing::error_of([] { make_policy("dqn", PolicyContext()); }).find("needs a trained network"),
            std::string::npos);
}
