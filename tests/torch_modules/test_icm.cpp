// Tests of torch_modules/src/icm.cpp, the ICM of docs/design.md#curiosity: the inverse and forward losses and the
// curiosity reward by hand on a network with hand-set weights, the masked inverse model, sizes, seeded initialisation.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <vector>

#include "m2as/torch_modules/icm.h"
#include "torch_util.h"

using namespace m2as;
using m2as::testing::generator;
using m2as::testing::same;
using m2as::testing::snapshot;

namespace {
class ICMTest : public m2as::testing::OneThread {};

// X = 2, A = 3, no one-hot, every part one Linear layer: φ = ELU(o), logits = [φ_1, φ_2, φ'_1 + φ'_2],
// φ̂ = [φ_1 + [a = 0], φ_2 + 2 [a = 2]].
torch_modules::ICM hand_made(double beta, double eta) {
  torch_modules::ICM icm(torch_modules::ICMOptions(2, 3, 0)
                             .encoder_hidden({})
                             .feature_dim(2)
                             .inverse_hidden({})
                             .forward_hidden({})
                             .beta(beta)
                             .eta(eta));
  torch::NoGradGuard no_grad;
  auto params = icm->named_parameters();
  params["encoder.0.weight"].copy_(torch::eye(2));
  params["encoder.0.bias"].zero_();
  params["inverse.0.weight"].copy_(
      torch::tensor({1.f, 0.f, 0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 0.f, 1.f, 1.f}).view({3, 4}));
  params["inverse.0.bias"].zero_();
  params["forward.0.weight"].copy_(torch::tensor({1.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 2.f}).view({2, 5}));
  params["forward.0.bias"].zero_();
  return icm;
}
}  // namespace

TEST_F(ICMTest, LossesAndRewardByHand) {
  const double beta = 0.2, eta = 0.01;
  auto icm = hand_made(beta, eta);
  // Row 0: o = (1, −1), o' = (0.5, 2), a = 2, every action valid. Row 1: o = (0, 0), o' = (−1, 1), a = 0, action 1
  // masked.
  auto obs = torch::tensor({1.f, -1.f, 0.f, 0.f}).view({2, 2});
  auto next = torch::tensor({0.5f, 2.f, -1.f, 1.f}).view({2, 2});
  auto action = torch::tensor({2, 0}, torch::kLong);
  auto mask = torch::tensor({true, true, true, true, false, true}).view({2, 3});
  auto head = torch::zeros({2}, torch::kLong);
  const auto l = icm->losses(obs, head, action, next, mask);

  const double elu_m1 = std::exp(-1.0) - 1;  // ELU(−1)
  // Row 0: φ = (1, ELU(−1)), φ' = (0.5, 2): logits (1, ELU(−1), 2.5), a = 2.
  const double inv0 = std::log(std::exp(1.0) + std::exp(elu_m1) + std::exp(2.5)) - 2.5;
  // φ̂ = (1, ELU(−1) + 2) against (0.5, 2).
  const double fwd0 = 0.5 * (0.25 + std::pow(elu_m1 + 2 - 2, 2));
  // Row 1: φ = (0, 0), φ' = (ELU(−1), 1): logits (0, 0, ELU(−1) + 1) with action 1 masked, a = 0.
  const double inv1 = std::log(std::exp(0.0) + std::exp(elu_m1 + 1)) - 0.0;
  // φ̂ = (0 + 1, 0) against (ELU(−1), 1).
  const double fwd1 = 0.5 * (std::pow(1 - elu_m1, 2) + 1.0);
  EXPECT_NEAR(l.inverse[0].item<double>(), inv0, 1e-6);
  EXPECT_NEAR(l.inverse[1].item<double>(), inv1, 1e-6);
  EXPECT_NEAR(l.forward[0].item<double>(), fwd0, 1e-6);
  EXPECT_NEAR(l.forward[1].item<double>(), fwd1, 1e-6);
  EXPECT_NEAR(l.total.item<double>(), (1 - beta) * (inv0 + inv1) / 2 + beta * (fwd0 + fwd1) / 2, 1e-6);
  EXPECT_TRUE(l.total.requires_grad());
  const auto r = icm->intrinsic_reward(obs, head, action, next);
  EXPECT_NEAR(r[0].item<double>(), eta * fwd0, 1e-8);
  EXPECT_NEAR(r[1].item<double>(), eta * fwd1, 1e-8);
  EXPECT_FALSE(r.requires_grad());
}

TEST_F(ICMTest, TheInverseModelPutsNoMassOnInvalidActions) {
  torch::manual_seed(3);
  torch_modules::ICM icm(torch_modules::ICMOptions(6, 5, 3).feature_dim(4).encoder_hidden({8}));
  auto obs = torch::randn({4, 6}), next = torch::randn({4, 6});
  auto head = torch::tensor({0, 1, 2, 1}, torch::kLong);
  auto mask = torch::tensor({true, false, true, false, true, false, false, false, false, true,
                             true, true,  true, true,  true, false, true,  false, true,  false})
                  .view({4, 5});
  auto action = torch::tensor({2, 4, 0, 3}, torch::kLong);
  const auto phi = icm->features(obs, head), next_phi = icm->features(next, head);
  const auto p = torch::softmax(icm->inverse_logits(phi, next_phi, mask), 1);
  const auto invalid = p.masked_select(mask.logical_not());
  ASSERT_EQ(invalid.numel(), 9);
  EXPECT_TRUE(torch::equal(invalid, torch::zeros_like(invalid)));
  EXPECT_TRUE(torch::allclose(p.sum(1), torch::ones({4}), 1e-6, 1e-6));
  auto l = icm->losses(obs, head, action, next, mask);
  l.total.backward();
  for (const auto& param : icm->parameters()) EXPECT_TRUE(torch::isfinite(param.grad()).all().item<bool>());
  // An action outside its row's mask is refused.
  EXPECT_THROW(icm->losses(obs, head, torch::tensor({1, 4, 0, 3}, torch::kLong), next, mask), c10::Error);
}

TEST_F(ICMTest, TheModalityOneHotChangesTheFeatures) {
  torch_modules::ICM icm(torch_modules::ICMOptions(3, 4, 2));
  icm->reset_parameters(generator(5));
  auto obs = torch::randn({1, 3}).expand({2, 3}).contiguous();
  const auto phi = icm->features(obs, torch::tensor({0, 1}, torch::kLong));
  EXPECT_EQ(phi.sizes(), (std::vector<int64_t>{2, 32}));
  EXPECT_FALSE(torch::allclose(phi[0], phi[1]));
}

TEST_F(ICMTest, TheSameGeneratorSeedGivesTheSameModule) {
  torch_modules::ICM a(torch_modules::ICMOptions(5, 4, 3)), b(torch_modules::ICMOptions(5, 4, 3)),
      c(torch_modules::ICMOptions(5, 4, 3));
  a->reset_parameters(generator(9));
  b->reset_parameters(generator(9));
  c->reset_parameters(generator(10));
  EXPECT_TRUE(same(snapshot(a), snapshot(b)));
  EXPECT_FALSE(same(snapshot(a), snapshot(c)));
}
