// Tests of envs/perceived/src/lattice.cpp, the lattice rule of docs/design.md#expected-gains: its error against random
// draws of the same size, and its points by hand.
#include <ATen/CPUGeneratorImpl.h>
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "m2as/core/error.h"
#include "m2as/envs/perceived/lattice.h"

using namespace m2as;

TEST(LatticeRule, EstimatesNormalExpectationsBetterThanRandomDrawsOfTheSameSize) {
  auto normal_cdf = [](double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); };
  // A half-plane's probability (the near piecewise-constant gains are sums of such), exactly
  // P(z₁ + 0.5 z₂ > 0.3) = 1 − Φ(0.3 / √1.25), and a smooth moment E[z₁² z₂²] = 1.
  const double exact = 1.0 - normal_cdf(0.3 / std::sqrt(1.25));
  auto gen = at::make_generator<at::CPUGeneratorImpl>(11);
  double lattice_sq = 0, random_sq = 0, moment_err = 0;
  const int shifts = 20, n = 377;
  for (int t = 0; t < shifts; ++t) {
    auto z = envs::lattice_normal(n, at::rand({2}, gen, torch::kDouble));
    ASSERT_EQ(z.sizes(), (std::vector<int64_t>{n, 2}));
    auto r = at::randn({n, 2}, gen, torch::kDouble);
    auto p = [&](const torch::Tensor& x) {
      return (x.select(1, 0) + 0.5 * x.select(1, 1) > 0.3).to(torch::kDouble).mean().item<double>();
    };
    lattice_sq += std::pow(p(z) - exact, 2);
    random_sq += std::pow(p(r) - exact, 2);
    moment_err =
        std::max(moment_err, std::abs((z.select(1, 0).square() * z.select(1, 1).square()).mean().item<double>() - 1));
  }
  const double lattice_rmse = std::sqrt(lattice_sq / shifts), random_rmse = std::sqrt(random_sq / shifts);
  EXPECT_LT(lattice_rmse, random_rmse / 3) << lattice_rmse << " vs " << random_rmse;
  EXPECT_LT(moment_err, 0.1);
  // The unshifted points by hand for n = 5 (F_4 = 3): u = (i/5, 3i/5 mod 1), i = 1 → (0.2, 0.6).
  auto z5 = envs::lattice_normal(5, torch::zeros({2}, torch::kDouble));
  EXPECT_NEAR(normal_cdf(z5[1][0].item<double>()), 0.2, 1e-12);
  EXPECT_NEAR(normal_cdf(z5[1][1].item<double>()), 0.6, 1e-12);
  EXPECT_NEAR(normal_cdf(z5[2][1].item<double>()), 0.2, 1e-12);
  EXPECT_THROW(envs::lattice_normal(100, torch::zeros({2})), Error);  // not a Fibonacci number
  EXPECT_THROW(envs::lattice_normal(377, torch::zeros({3})), Error);
}
