// Tests of torch_modules/include/m2as/torch_modules/gaussian.h: the closed-form KLs against Monte Carlo and by
// hand, and the precision-weighted product of experts.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>

#include "m2as/torch_modules/gaussian.h"

using namespace m2as;

TEST(Gaussian, ClosedFormKlMatchesMonteCarlo) {
  torch::manual_seed(0);
  torch_modules::Gaussian q{torch::tensor({{0.3, -1.2}}), torch::tensor({{-0.5, 0.4}})};
  torch_modules::Gaussian p{torch::tensor({{-0.2, 0.5}}), torch::tensor({{0.2, -0.3}})};
  const double closed = torch_modules::kl_divergence(q, p).item<double>();
  // E_q[log q(z) − log p(z)] with 400k samples.
  auto gen = at::make_generator<at::CPUGeneratorImpl>(7);
  const int64_t n = 400000;
  auto z = q.mu + (0.5 * q.logvar).exp() * at::randn({n, 2}, gen, torch::kDouble);
  auto log_density = [&](const torch_modules::Gaussian& g) {
    return (-0.5 * ((z - g.mu).pow(2) / g.logvar.exp() + g.logvar + std::log(2 * M_PI))).sum(1);
  };
  const double mc = (log_density(q) - log_density(p)).mean().item<double>();
  EXPECT_GT(closed, 0.5);
  EXPECT_NEAR(closed, mc, 0.01);
}

TEST(Gaussian, KlToStandardNormalEqualsGeneralFormAndIsZeroAtPrior) {
  torch_modules::Gaussian q{torch::tensor({{0.7, -0.1, 2.0}}), torch::tensor({{0.3, -2.0, 0.0}})};
  torch_modules::Gaussian prior{torch::zeros({1, 3}), torch::zeros({1, 3})};
  EXPECT_NEAR(torch_modules::kl_to_standard_normal(q).item<double>(),
              torch_modules::kl_divergence(q, prior).item<double>(), 1e-6);
  EXPECT_NEAR(torch_modules::kl_to_standard_normal(prior).item<double>(), 0.0, 1e-12);
  // Hand value: ½ Σ (e^lv + mu² − 1 − lv).
  double hand = 0;
  double mu[] = {0.7, -0.1, 2.0}, lv[] = {0.3, -2.0, 0.0};
  for (int i = 0; i < 3; ++i) hand += 0.5 * (std::exp(lv[i]) + mu[i] * mu[i] - 1 - lv[i]);
  EXPECT_NEAR(torch_modules::kl_to_standard_normal(q).item<double>(), hand, 1e-5);
}

TEST(Gaussian, ProductOfExpertsIsPrecisionWeighted) {
  torch_modules::Gaussian a{torch::tensor({{1.0}}), torch::tensor({{std::log(0.5)}})};    // precision 2
  torch_modules::Gaussian b{torch::tensor({{-2.0}}), torch::tensor({{std::log(0.25)}})};  // precision 4
  auto poe = torch_modules::product_of_experts({a, b}, /*with_prior=*/true);              // + precision 1
  EXPECT_NEAR(poe.mu.item<double>(), (2 * 1.0 + 4 * -2.0) / 7.0, 1e-6);
  EXPECT_NEAR(poe.logvar.item<double>(), std::log(1.0 / 7.0), 1e-6);
}
