// Tests of envs/perceived/src/class_belief.cpp, the class belief of docs/design.md#class-belief, in closed form on a
// hand-made belief, and of the perceived environment's class_kl reward that reads it.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <utility>
#include <vector>

#include "envs/perceived/perceived_env_util.h"
#include "m2as/core/error.h"
#include "m2as/envs/perceived/class_belief.h"
#include "m2as/envs/perceived/perceived_env.h"

using namespace m2as;
using namespace m2as::envs;
using m2as::testing::env_vae;
using m2as::testing::slot_of;
using m2as::testing::small_env_options;

namespace {

// A hand-made class belief for M = 3 modalities, C = 2 classes, D_z = 2: subset s's classifier
// has class means (−s, 0) and (s, 0), unit variances; prior 1/4, 3/4.
ClassBelief hand_belief(double smoothing = 0.0) {
  std::vector<torch_modules::GaussianNaiveBayes> by(8);
  for (int s = 1; s < 8; ++s)
    by[s].set_state(torch::tensor({{-1.0 * s, 0.0}, {1.0 * s, 0.0}}, torch::kDouble),
                    torch::ones({2, 2}, torch::kDouble), torch::log(torch::tensor({0.5, 0.5}, torch::kDouble)));
  return ClassBelief(std::move(by), torch::log(torch::tensor({0.25, 0.75}, torch::kDouble)), smoothing);
}

}  // namespace

TEST(ClassBelief, PriorBeforeAnyObservationThenTheObservingSubsetsClassifier) {
  const auto belief = hand_belief();
  auto mu = torch::tensor({{0.5f, 3.0f}, {0.5f, 3.0f}, {0.5f, 3.0f}});
  auto lp = belief.log_posterior(mu, {0, 1, 5});
  EXPECT_NEAR(std::exp(lp[0][0].item<double>()), 0.25, 1e-12);
  // Subset s: log p(1)/p(0) = [−(x − s)² + (x + s)²] / 2 = 2 s x (the y terms cancel).
  for (auto [row, s] : {std::pair{1, 1}, std::pair{2, 5}}) {
    const double p1 = 1.0 / (1.0 + std::exp(-2.0 * s * 0.5));
    EXPECT_NEAR(std::exp(lp[row][1].item<double>()), p1, 1e-9) << "subset " << s;
  }
  EXPECT_THROW(belief.log_posterior(mu, {0, 8, 1}), Error);  // no such subset
  // Smoothing mixes in the prior: (1 − ε) p + ε p(c).
  const double p1 = 1.0 / (1.0 + std::exp(-1.0));
  EXPECT_NEAR(std::exp(hand_belief(0.1).log_posterior(mu.slice(0, 0, 1), {1})[0][1].item<double>()),
              0.9 * p1 + 0.1 * 0.75, 1e-9);
  EXPECT_THROW(hand_belief(1.0), Error);
}

TEST(ClassBelief, InformationIsTheKlOfTheClassBeliefsAfterAndBefore) {
  const auto belief = hand_belief();
  auto before = torch::tensor({{0.f, 0.f}, {0.3f, 0.f}, {0.3f, 0.f}});
  auto after = torch::tensor({{-0.4f, 0.f}, {0.3f, 0.f}, {0.3f, 0.f}});
  auto info = belief.information(before, {0, 2, 2}, after, {1, 2, 3});
  // Row 0: prior (1/4, 3/4) → subset 1 at x = −0.4: p1 = σ(−0.8).
  const double a1 = 1.0 / (1.0 + std::exp(0.8)), a0 = 1.0 - a1;
  EXPECT_NEAR(info[0].item<float>(), a0 * std::log(a0 / 0.25) + a1 * std::log(a1 / 0.75), 1e-6);
  EXPECT_NEAR(info[1].item<float>(), 0.f, 1e-7);  // same subset, same embedding: nothing learnt
  // Row 2: subset 2 → 3 at x = 0.3: p1 = σ(1.2) → σ(1.8).
  const double b1 = 1.0 / (1.0 + std::exp(-1.2)), c1 = 1.0 / (1.0 + std::exp(-1.8));
  EXPECT_NEAR(info[2].item<float>(), (1 - c1) * std::log((1 - c1) / (1 - b1)) + c1 * std::log(c1 / b1), 1e-6);
}

TEST(ClassBelief, ClassKlRewardIsTheClassInformationOfTheObservation) {
  auto opts = small_env_options(5).reward_measure(RewardMeasure::kClassKl);
  PerceivedEnv env(opts, env_vae(), 1);
  env.reset(0, 5);
  EXPECT_THROW(env.step(torch::tensor({0, 4, 4}, torch::kLong)), Error);  // no belief yet
  env.set_class_belief(hand_belief());
  env.reset(0, 5);
  const auto b = env.batch();
  const int target = static_cast<int>(b.candidate_object[0][0].item<int64_t>());
  const int lidar_slot = slot_of(b, 1, target);
  ASSERT_GE(lidar_slot, 0);
  auto r = env.step(torch::tensor({0, 4, 4}, torch::kLong));  // the camera observes; the others stop
  auto mu_cam = env.mu(0)[target].unsqueeze(0).clone();
  const auto belief = hand_belief();
  EXPECT_NEAR(r.robot_reward[0].item<float>(),
              belief.information(torch::zeros({1, 2}), {0}, mu_cam, {1})[0].item<float>(), 1e-6);
  EXPECT_EQ(r.robot_reward[1].item<float>(), 0.f);  // NOP
  // And the gains of the remaining candidates use the same measure (non-negative, padding −1).
  auto g = env.expected_gains(GainEstimate::kBelief);
  EXPECT_TRUE((g.select(0, 0).slice(0, 0, 4) >= 0).all().item<bool>());
  // A belief for another latent size or modality count is refused.
  std::vector<torch_modules::GaussianNaiveBayes> by(4);
  for (int s = 1; s < 4; ++s)
    by[s].set_state(torch::zeros({2, 2}, torch::kDouble), torch::ones({2, 2}, torch::kDouble),
                    torch::zeros({2}, torch::kDouble));
  EXPECT_THROW(env.set_class_belief(ClassBelief(by, torch::zeros({2}, torch::kDouble))), Error);
}

TEST(ClassBelief, ANopMarksPoIsDoneButOnlyRealObservationsCountAsObserved) {
  auto opts = small_env_options(5).reward_measure(RewardMeasure::kClassKl);
  PerceivedEnv env(opts, env_vae(), 1);
  env.set_class_belief(hand_belief());
  env.reset(0, 5);
  const int n = static_cast<int>(env.batch().candidate_object[1][0].item<int64_t>());
  // Camera and proximity stop (marking every PoI done for them) before the lidar observes n.
  auto r = env.step(torch::tensor({4, 0, 4}, torch::kLong));
  EXPECT_EQ(env.visits(0)[n], 0b111);
  EXPECT_EQ(env.observed(0)[n], 0b010);
  // The reward reads the lidar's classifier (subset 2), not the camera + lidar one.
  auto mu = env.mu(0)[n].unsqueeze(0).clone();
  EXPECT_NEAR(r.robot_reward[1].item<float>(),
              hand_belief().information(torch::zeros({1, 2}), {0}, mu, {2})[0].item<float>(), 1e-6);
}
