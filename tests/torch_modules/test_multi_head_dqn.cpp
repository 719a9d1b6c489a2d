// Tests of torch_modules/src/multi_head_dqn.cpp, the M-headed DQN of docs/design.md#dqn: sizes, head
// routing under both dispatches, gradients of unused heads, seeded initialisation.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <string>
#include <vector>

#include "m2as/torch_modules/multi_head_dqn.h"
#include "torch_util.h"

using namespace m2as;
using m2as::testing::generator;
using m2as::testing::same;
using m2as::testing::snapshot;

namespace {
class MultiHeadDQNTest : public m2as::testing::OneThread {};
}  // namespace

TEST_F(MultiHeadDQNTest, ShapesAndParameterCountOfTheBenchmarkNetwork) {
  torch_modules::MultiHeadDQN net(torch_modules::MultiHeadDQNOptions(12, 5, 3));
  int64_t n = 0;
  for (const auto& p : net->parameters()) n += p.numel();
  // Trunk 12·128+128 + 128·128+128; three heads 128·64+64 + 64·5+5.
  EXPECT_EQ(n, (12 * 128 + 128 + 128 * 128 + 128) + 3 * (128 * 64 + 64 + 64 * 5 + 5));
  auto s = torch::randn({7, 12});
  EXPECT_EQ(net->forward(s, torch::tensor({0, 1, 2, 0, 1, 2, 2}, torch::kLong)).sizes(), (std::vector<int64_t>{7, 5}));
  EXPECT_EQ(net->forward_all(s).sizes(), (std::vector<int64_t>{7, 3, 5}));
  EXPECT_EQ(net->forward(torch::zeros({0, 12}), torch::zeros({0}, torch::kLong)).sizes(), (std::vector<int64_t>{0, 5}));
}

TEST_F(MultiHeadDQNTest, EachRowGoesThroughTheHeadOfItsModality) {
  for (auto dispatch : {torch_modules::HeadDispatch::kSelect, torch_modules::HeadDispatch::kGather}) {
    torch::manual_seed(1);
    torch_modules::MultiHeadDQN net(
        torch_modules::MultiHeadDQNOptions(5, 4, 3).trunk_hidden({9, 7}).head_hidden({6}).dispatch(dispatch));
    auto s = torch::randn({10, 5});
    auto head = torch::tensor({2, 0, 0, 1, 2, 2, 1, 0, 2, 1}, torch::kLong);
    auto q = net->forward(s, head);
    auto all = net->forward_all(s);
    for (int64_t b = 0; b < 10; ++b) {
      const int64_t m = head[b].item<int64_t>();
      auto one = net->head_forward(m, net->features(s.narrow(0, b, 1)));
      EXPECT_TRUE(torch::allclose(q[b], all[b][m], 1e-6, 1e-6)) << "row " << b;
      EXPECT_TRUE(torch::allclose(q[b], one[0], 1e-6, 1e-6)) << "row " << b;
    }
  }
  torch_modules::MultiHeadDQN net(torch_modules::MultiHeadDQNOptions(5, 4, 3));
  EXPECT_THROW(net->forward(torch::randn({2, 5}), torch::tensor({0, 3}, torch::kLong)), c10::Error);
}

TEST_F(MultiHeadDQNTest, AHeadWithoutRowsGetsNoGradient) {
  torch::manual_seed(2);
  torch_modules::MultiHeadDQN net(torch_modules::MultiHeadDQNOptions(5, 4, 3).trunk_hidden({8}).head_hidden({6}));
  net->forward(torch::randn({6, 5}), torch::tensor({0, 1, 0, 1, 1, 0}, torch::kLong)).sum().backward();
  for (const auto& p : net->named_parameters()) {
    const bool used = p.key().rfind("head2", 0) != 0;
    const bool has = p.value().grad().defined() && p.value().grad().abs().sum().item<double>() > 0;
    EXPECT_EQ(has, used) << p.key();
  }
}

TEST_F(MultiHeadDQNTest, ResetParametersIsFixedByTheGeneratorAndUsesLinearsBounds) {
  torch_modules::MultiHeadDQN a(torch_modules::MultiHeadDQNOptions(12, 5, 3)),
      b(torch_modules::MultiHeadDQNOptions(12, 5, 3));
  a->reset_parameters(generator(42));
  b->reset_parameters(generator(42));
  EXPECT_TRUE(same(snapshot(a), snapshot(b)));
  auto w = a->trunk()->ptr(0)->as<torch::nn::Linear>()->weight;
  EXPECT_LE(w.abs().max().item<double>(), 1 / std::sqrt(12.0));
  EXPECT_GT(w.abs().max().item<double>(), 0.9 / std::sqrt(12.0));
}
