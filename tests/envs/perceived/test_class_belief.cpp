// Tests of envs/perceived/src/class_belief.cpp, the class filter of docs/design.md#class-belief, in closed form on
// hand-made likelihoods (the first observation, the order of observations, the information of a step, the expected
// information against a quadrature of the mutual information, a sweep's expected gains against I(C; readings) and
// H(C)), and of the perceived environment that carries one filter per PoI (the class_kl reward, credit within a step).
#include <ATen/CPUGeneratorImpl.h>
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

// One Gaussian likelihood per class: means [C, D], standard deviations [C, D].
torch_modules::GaussianNaiveBayes likelihood(const torch::Tensor& means, const torch::Tensor& sd) {
  torch_modules::GaussianNaiveBayes nb;
  nb.set_state(means.to(torch::kDouble), sd.to(torch::kDouble).pow(2),
               torch::zeros({means.size(0)}, torch::kDouble));  // the filter does not read this prior
  return nb;
}

// M = 3 modalities, C = 2 classes, D = 2: modality m's class means (−(m + 1), 0) and (m + 1, 0), unit variances;
// prior 1/4, 3/4.
ClassBelief hand_belief(double smoothing = 0.0) {
  std::vector<torch_modules::GaussianNaiveBayes> by;
  for (int m = 0; m < 3; ++m)
    by.push_back(likelihood(torch::tensor({{-1.0 * (m + 1), 0.0}, {1.0 * (m + 1), 0.0}}), torch::ones({2, 2})));
  return ClassBelief(std::move(by), torch::log(torch::tensor({0.25, 0.75}, torch::kDouble)), smoothing);
}

// M = 3 modalities, C = 3 classes, D = 1, with overlapping likelihoods (no modality alone identifies a class).
ClassBelief three_class_belief(double smoothing) {
  std::vector<torch_modules::GaussianNaiveBayes> by;
  by.push_back(likelihood(torch::tensor({{-1.0}, {0.0}, {1.0}}), torch::full({3, 1}, 0.8)));
  by.push_back(likelihood(torch::tensor({{0.5}, {-1.0}, {0.5}}), torch::full({3, 1}, 0.7)));
  by.push_back(likelihood(torch::tensor({{0.0}, {1.0}, {-1.0}}), torch::tensor({{0.6}, {0.9}, {0.7}})));
  return ClassBelief(std::move(by), torch::log(torch::tensor({0.5, 0.3, 0.2}, torch::kDouble)), smoothing);
}

// S standard-normal nodes [S, D] at the midpoint quantiles (every dimension the same: enough for D = 1).
torch::Tensor quantile_nodes(int S, int D = 1) {
  auto u = (torch::arange(S, torch::kDouble) + 0.5) / S;
  return (std::sqrt(2.0) * torch::erfinv(2 * u - 1)).unsqueeze(1).expand({S, D}).contiguous();
}

// I(C; Y_m) under belief b (one row, [1, C]), D = 1, by the trapezoid rule on a fine grid of y:
// ∫ Σ_c b(c) L(y | c) log(L(y | c) / Σ_c' b(c') L(y | c')) dy.
double quadrature_information(const ClassBelief& belief, const torch::Tensor& log_b, int m) {
  auto y = torch::linspace(-12, 12, 24001, torch::kDouble).unsqueeze(1);
  auto ll = belief.log_likelihood(m, y);                                 // [G, C]
  auto log_joint = ll + log_b;                                           // log b(c) L(y | c)
  auto log_marginal = torch::logsumexp(log_joint, 1, /*keepdim=*/true);  // log p(y)
  auto integrand = (log_joint.exp() * (ll - log_marginal)).sum(1);
  return torch::trapezoid(integrand, y.squeeze(1)).item<double>();
}

}  // namespace

TEST(ClassBelief, FirstObservationIsTheSmoothedNaiveBayesPosterior) {
  const auto belief = hand_belief();
  auto y = torch::tensor({{0.5, 3.0}, {0.5, 3.0}});
  auto lp = belief.update(belief.prior(2), 0, y);
  // Modality 0, means ±1: log p(1)/p(0) = log 3 + [(y + 1)² − (y − 1)²] / 2 = log 3 + 2 y (the second axis cancels).
  const double odds = 3.0 * std::exp(2 * 0.5), p1 = odds / (1 + odds);
  EXPECT_NEAR(std::exp(lp[0][1].item<double>()), p1, 1e-12);
  // Smoothing: L = (1 − ε) N + ε p(y) gives (1 − ε) p(c | y) + ε p(c) after one observation.
  const auto smooth = hand_belief(0.1);
  EXPECT_NEAR(std::exp(smooth.update(smooth.prior(1), 0, y.slice(0, 0, 1))[0][1].item<double>()), 0.9 * p1 + 0.1 * 0.75,
              1e-12);
  EXPECT_THROW(hand_belief(1.0), Error);
  EXPECT_THROW(belief.update(belief.prior(1), 3, y.slice(0, 0, 1)), Error);  // no modality 3
}

TEST(ClassBelief, TheOrderOfTwoObservationsDoesNotChangeTheBelief) {
  const auto belief = three_class_belief(0.05);
  auto y0 = torch::tensor({{0.3}}), y2 = torch::tensor({{-0.8}});
  auto a = belief.update(belief.update(belief.prior(1), 0, y0), 2, y2);
  auto b = belief.update(belief.update(belief.prior(1), 2, y2), 0, y0);
  EXPECT_TRUE(torch::allclose(a, b, 0, 1e-12)) << a << b;
  // And it is the prior times both likelihoods, normalised.
  auto joint = belief.log_prior() + belief.log_likelihood(0, y0)[0] + belief.log_likelihood(2, y2)[0];
  EXPECT_TRUE(torch::allclose(a[0], joint - torch::logsumexp(joint, 0), 0, 1e-12));
}

TEST(ClassBelief, InformationIsTheKlOfTheBeliefsAfterAndBefore) {
  const auto before = torch::log(torch::tensor({{0.25, 0.75}, {0.5, 0.5}}, torch::kDouble));
  const auto after = torch::log(torch::tensor({{0.6, 0.4}, {0.5, 0.5}}, torch::kDouble));
  auto info = ClassBelief::information(after, before);
  EXPECT_NEAR(info[0].item<double>(), 0.6 * std::log(0.6 / 0.25) + 0.4 * std::log(0.4 / 0.75), 1e-12);
  EXPECT_NEAR(info[1].item<double>(), 0.0, 1e-15);
}

TEST(ClassBelief, ExpectedInformationIsTheMutualInformationOfClassAndReading) {
  for (double eps : {0.0, 0.05}) {
    const auto belief = three_class_belief(eps);
    const auto b = torch::log(torch::tensor({{0.5, 0.3, 0.2}, {0.1, 0.6, 0.3}}, torch::kDouble));
    const auto nodes = quantile_nodes(4000);
    const auto got = belief.expected_information(b, 1, nodes);
    for (int r = 0; r < 2; ++r)
      EXPECT_NEAR(got[r].item<double>(), quadrature_information(belief, b.slice(0, r, r + 1), 1), 2e-4)
          << "row " << r << ", eps " << eps;
    // One set of nodes per row gives the same.
    EXPECT_TRUE(torch::allclose(belief.expected_information(b, 1, nodes.unsqueeze(0).expand({2, 4000, 1})), got));
  }
  // A belief that is certain learns nothing.
  const auto certain = torch::log(torch::tensor({{1.0, 0.0, 0.0}}, torch::kDouble));
  EXPECT_NEAR(three_class_belief(0.05).expected_information(certain, 0, quantile_nodes(64))[0].item<double>(), 0.0,
              1e-12);
}

// A sweep (every modality once) under the filter's own model: the expected gains at each step, averaged over the
// histories the model draws, add up to I(C; Y_0, Y_1, Y_2) (the chain rule), which a 3-D quadrature gives, and stay
// below H(C). The realised gains' mean is the same quantity.
TEST(ClassBelief, ExpectedGainsOfASweepSumToTheMutualInformationAndStayBelowTheEntropy) {
  const double eps = 0.02;
  const auto belief = three_class_belief(eps);
  const auto prior = belief.log_prior().exp();
  // I(C; Y_0, Y_1, Y_2) by quadrature: H(C) − H(C | Y).
  const auto g = torch::linspace(-6, 6, 101, torch::kDouble);
  const double h = (g[1] - g[0]).item<double>();
  auto l0 = belief.log_likelihood(0, g.unsqueeze(1)), l1 = belief.log_likelihood(1, g.unsqueeze(1)),
       l2 = belief.log_likelihood(2, g.unsqueeze(1));  // [G, C]
  auto log_joint = belief.log_prior().view({1, 1, 1, 3}) + l0.view({-1, 1, 1, 3}) + l1.view({1, -1, 1, 3}) +
                   l2.view({1, 1, -1, 3});  // log p(c) p(y | c), [G, G, G, C]
  auto log_post = log_joint - torch::logsumexp(log_joint, 3, /*keepdim=*/true);
  const double entropy = -(prior * prior.log()).sum().item<double>();
  const double conditional = -(log_joint.exp() * log_post).sum().item<double>() * h * h * h;
  const double mutual = entropy - conditional;
  ASSERT_GT(mutual, 0.3);             // the modalities say something about the class …
  ASSERT_LT(mutual, entropy - 0.05);  // … but not everything

  // Histories from the filter's model: c ~ p(c), y_m ~ L_m(· | c) (the ε part: y from the marginal p_m(y)).
  const int H = 6000;
  auto gen = at::make_generator<at::CPUGeneratorImpl>(11);
  auto classes = torch::multinomial(prior, H, /*replacement=*/true, gen);
  const auto nodes = quantile_nodes(64);
  auto log_b = belief.prior(H);
  double expected_sum = 0, realised_sum = 0;
  for (int m = 0; m < 3; ++m) {
    expected_sum += belief.expected_information(log_b, m, nodes).mean().item<double>();
    const auto& nb = belief.by_modality()[m];
    auto from_marginal = torch::rand({H}, gen, torch::kDouble) < eps;
    auto drawn = torch::where(from_marginal, torch::multinomial(prior, H, true, gen), classes);
    auto y = nb.means().index_select(0, drawn) +
             nb.variances().sqrt().index_select(0, drawn) * torch::randn({H, 1}, gen, torch::kDouble);
    auto after = belief.update(log_b, m, y);
    realised_sum += ClassBelief::information(after, log_b).mean().item<double>();
    log_b = after;
  }
  EXPECT_NEAR(expected_sum, mutual, 0.01) << "quadrature " << mutual;
  EXPECT_LT(expected_sum, entropy);
  // The realised gains scatter more (sd about 0.6 per history), so a wider band.
  EXPECT_NEAR(realised_sum, mutual, 0.04);
}

TEST(ClassBelief, ClassKlRewardIsTheClassInformationOfTheObservation) {
  auto opts = small_env_options(5).reward_measure(RewardMeasure::kClassKl);
  PerceivedEnv env(opts, env_vae(), 1);
  env.reset(0, 5);
  EXPECT_THROW(env.step(torch::tensor({0, 4, 4}, torch::kLong)), Error);  // no belief yet
  EXPECT_EQ(env.stats(0).steps, 0);                                       // and nothing moved
  env.set_class_belief(hand_belief(0.01));
  env.reset(0, 5);
  const auto prior = env.class_log_belief(0).clone();
  EXPECT_TRUE(torch::allclose(prior[0], hand_belief().log_prior()));
  const int target = static_cast<int>(env.batch().candidate_object[0][0].item<int64_t>());
  auto r = env.step(torch::tensor({0, 4, 4}, torch::kLong));  // the camera observes; the others stop
  const auto after = env.class_log_belief(0);
  const double info = ClassBelief::information(after[target].unsqueeze(0), prior[target].unsqueeze(0)).item<double>();
  EXPECT_GT(info, 0.0);
  EXPECT_NEAR(r.robot_reward[0].item<float>(), info, 1e-6);
  EXPECT_NEAR(r.class_information[0].item<float>(), info, 1e-6);
  EXPECT_EQ(r.robot_reward[1].item<float>(), 0.f);  // NOP
  for (int n = 0; n < env.num_objects(); ++n)       // only the observed PoI's belief moved
    if (n != target) EXPECT_TRUE(torch::equal(after[n], prior[n])) << n;
  // The gains of the remaining candidates are the filter's expected information (non-negative, padding −1).
  auto g = env.expected_gains(GainEstimate::kBelief);
  EXPECT_TRUE((g.select(0, 0).slice(0, 0, 4) >= 0).all().item<bool>());
  // A belief for another latent size or modality count is refused.
  std::vector<torch_modules::GaussianNaiveBayes> two(2, likelihood(torch::zeros({2, 2}), torch::ones({2, 2})));
  EXPECT_THROW(env.set_class_belief(ClassBelief(two, torch::zeros({2}, torch::kDouble))), Error);
  std::vector<torch_modules::GaussianNaiveBayes> wide(3, likelihood(torch::zeros({2, 3}), torch::ones({2, 3})));
  EXPECT_THROW(env.set_class_belief(ClassBelief(wide, torch::zeros({2}, torch::kDouble))), Error);
}

TEST(ClassBelief, UnderLatentKlTheFilterStillFollowsEveryObservation) {
  PerceivedEnv env(small_env_options(5), env_vae(), 1);  // latent_kl reward
  env.set_class_belief(hand_belief(0.01));
  env.reset(0, 5);
  const int n = static_cast<int>(env.batch().candidate_object[1][0].item<int64_t>());
  const auto prior = env.class_log_belief(0).clone();
  auto r = env.step(torch::tensor({4, 0, 4}, torch::kLong));  // the lidar observes n
  const double info =
      ClassBelief::information(env.class_log_belief(0)[n].unsqueeze(0), prior[n].unsqueeze(0)).item<double>();
  EXPECT_NEAR(r.class_information[1].item<float>(), info, 1e-6);
  EXPECT_NE(r.kl[1].item<float>(), r.class_information[1].item<float>());  // the reward's gain is the latent KL
  EXPECT_EQ(env.visits(0)[n], 0b111);                                      // NOPs mark PoIs done …
  EXPECT_EQ(env.observed(0)[n], 0b010);                                    // … but only the lidar observed
}

// Two robots observing one PoI in the same joint step: with expected_reward the second is paid the expected
// information of the belief the first left, not of the belief both decided on.
TEST(ClassBelief, TheSecondRobotOnAPoIIsPaidWhatItAddsAfterTheFirst) {
  // The camera's likelihood separates the two classes almost surely; the lidar's is as in hand_belief.
  std::vector<torch_modules::GaussianNaiveBayes> by{
      likelihood(torch::tensor({{-200.0, 0.0}, {200.0, 0.0}}), torch::ones({2, 2})),
      likelihood(torch::tensor({{-1.0, 0.0}, {1.0, 0.0}}), torch::ones({2, 2})),
      likelihood(torch::tensor({{-1.0, 0.0}, {1.0, 0.0}}), torch::ones({2, 2}))};
  const ClassBelief belief(by, torch::log(torch::tensor({0.25, 0.75}, torch::kDouble)), 0.0);
  auto opts = small_env_options(5).reward_measure(RewardMeasure::kClassKl).expected_reward(true);
  PerceivedEnv env(opts, env_vae(), 1);
  env.set_class_belief(belief);
  env.reset(0, 5);
  const auto b = env.batch();
  const int target = static_cast<int>(b.candidate_object[0][0].item<int64_t>());
  const int lidar_slot = slot_of(b, 1, target);
  ASSERT_GE(lidar_slot, 0);
  // The lidar's expected gain on the prior, what it was paid before the filter credited robots in turn.
  const double unsequenced = env.expected_gains(GainEstimate::kBelief, 2)[1][lidar_slot].item<float>();
  ASSERT_GT(unsequenced, 0.05);
  auto r = env.step(torch::tensor({0, lidar_slot, 4}, torch::kLong));
  const double certainty = env.class_log_belief(0)[target].exp().max().item<double>();
  ASSERT_GT(certainty, 1 - 1e-6) << "the camera's reading did not settle the class";
  // The camera is paid its gain on the prior; the lidar almost nothing, as the camera left nothing to learn.
  const double lambda = opts.travel_cost();
  const double cam_expected =
      r.candidate_reward[0][0].item<float>() + lambda * b.candidate_distance[0][0].item<float>();
  EXPECT_GT(cam_expected, 0.3);
  EXPECT_LT(r.robot_reward[1].item<float>(), 1e-4);
  EXPECT_NEAR(r.candidate_reward[1][lidar_slot].item<float>(), r.robot_reward[1].item<float>(), 1e-7);
}

namespace {
// KL(a ‖ b) of two log-beliefs [C], by hand.
double kl_of(const torch::Tensor& log_a, const torch::Tensor& log_b) {
  return (log_a.exp() * (log_a - log_b)).sum().item<double>();
}
}  // namespace

// The difference reward (docs/design.md#difference-reward), realised: D_k = G − G_{−k} on the PoI robot k observed,
// with b_{−k} recovered from a second world of the same seed in which only the camera acts (its reading is the same:
// it acts first), never from the code under test.
TEST(ClassBelief, ADifferenceRewardIsTheTeamsGainLessItsGainWithoutTheRobot) {
  auto opts = small_env_options(5).reward_measure(RewardMeasure::kClassKl).team_reward(TeamReward::kDifference);
  EXPECT_THROW(PerceivedEnv(small_env_options(5).team_reward(TeamReward::kDifference), env_vae(), 1), Error);
  PerceivedEnv both(opts, env_vae(), 1), camera(opts, env_vae(), 1);
  for (auto* env : {&both, &camera}) {
    env->set_class_belief(hand_belief(0.01));
    env->reset(0, 5);
  }
  const auto b = both.batch();
  const int target = static_cast<int>(b.candidate_object[0][0].item<int64_t>());
  const int lidar_slot = slot_of(b, 1, target);
  ASSERT_GE(lidar_slot, 0);
  const auto b0 = both.class_log_belief(0)[target].clone();
  const auto r = both.step(torch::tensor({0, lidar_slot, 4}, torch::kLong));
  camera.step(torch::tensor({0, 4, 4}, torch::kLong));
  const auto all = both.class_log_belief(0)[target].clone(), without_lidar = camera.class_log_belief(0)[target].clone();
  auto without_camera = b0 + all - without_lidar;
  without_camera = without_camera - without_camera.logsumexp(0);
  const double team = kl_of(all, b0), lambda = opts.travel_cost();
  ASSERT_GT(kl_of(without_lidar, b0), 0.01);
  const double d_camera = team - kl_of(without_camera, b0) - lambda * b.candidate_distance[0][0].item<float>();
  const double d_lidar = team - kl_of(without_lidar, b0) - lambda * b.candidate_distance[1][lidar_slot].item<float>();
  ASSERT_TRUE(r.difference_reward.defined());
  EXPECT_NEAR(r.difference_reward[0].item<float>(), d_camera, 1e-5);
  EXPECT_NEAR(r.difference_reward[1].item<float>(), d_lidar, 1e-5);
  EXPECT_EQ(r.difference_reward[2].item<float>(), 0.f);  // NOP
  // The two credits differ for the camera (the KL of a product of likelihoods is not the sum of the KLs): under credit
  // in turn it is paid its gain on the prior.
  EXPECT_GT(std::abs(r.difference_reward[0].item<float>() - r.robot_reward[0].item<float>()), 1e-3);
  EXPECT_NEAR(r.robot_reward[0].item<float>(),
              kl_of(without_lidar, b0) - lambda * b.candidate_distance[0][0].item<float>(), 1e-5);
  // Robots on different PoIs: each difference reward is the robot's own gain.
  PerceivedEnv apart(opts, env_vae(), 1);
  apart.set_class_belief(hand_belief(0.01));
  apart.reset(0, 5);
  int other = -1;
  for (int i = 0; i < 4 && other < 0; ++i)
    if (apart.batch().candidate_object[1][i].item<int64_t>() != target &&
        apart.batch().candidate_object[1][i].item<int64_t>() >= 0)
      other = i;
  ASSERT_GE(other, 0);
  const auto ra = apart.step(torch::tensor({0, other, 4}, torch::kLong));
  for (int k = 0; k < 3; ++k)
    EXPECT_NEAR(ra.difference_reward[k].item<float>(), ra.robot_reward[k].item<float>(), 1e-6);
}

// Expected, the last robot on a PoI is paid what it adds after the others (its reward in turn), every action's reward
// is the difference reward's, and the first robot's differs from its reward in turn.
TEST(ClassBelief, AnExpectedDifferenceRewardIsTheGainOnTheBeliefWithoutTheRobot) {
  std::vector<torch_modules::GaussianNaiveBayes> by{
      likelihood(torch::tensor({{-2.0, 0.0}, {2.0, 0.0}}), torch::ones({2, 2})),
      likelihood(torch::tensor({{-1.0, 0.0}, {1.0, 0.0}}), torch::ones({2, 2})),
      likelihood(torch::tensor({{-1.0, 0.0}, {1.0, 0.0}}), torch::ones({2, 2}))};
  const ClassBelief belief(by, torch::log(torch::tensor({0.25, 0.75}, torch::kDouble)), 0.0);
  auto opts = small_env_options(5).reward_measure(RewardMeasure::kClassKl).expected_reward(true);
  PerceivedEnv turn(opts, env_vae(), 1),
      diff(PerceivedEnvOptions(opts).team_reward(TeamReward::kDifference), env_vae(), 1);
  for (auto* env : {&turn, &diff}) {
    env->set_class_belief(belief);
    env->reset(0, 5);
  }
  const auto b = diff.batch();
  const int target = static_cast<int>(b.candidate_object[0][0].item<int64_t>());
  const int lidar_slot = slot_of(b, 1, target);
  ASSERT_GE(lidar_slot, 0);
  const auto actions = torch::tensor({0, lidar_slot, 4}, torch::kLong);
  const auto rt = turn.step(actions), rd = diff.step(actions);
  EXPECT_TRUE(torch::equal(rt.robot_reward, rd.robot_reward));  // the credit in turn is unchanged
  EXPECT_FALSE(rt.difference_reward.defined());
  EXPECT_NEAR(rd.difference_reward[1].item<float>(), rt.robot_reward[1].item<float>(), 1e-5);
  EXPECT_GT(std::abs(rd.difference_reward[0].item<float>() - rt.robot_reward[0].item<float>()), 1e-4);
  EXPECT_NEAR(rd.candidate_reward[0][0].item<float>(), rd.difference_reward[0].item<float>(), 1e-7);
  EXPECT_NEAR(rd.candidate_reward[1][lidar_slot].item<float>(), rd.difference_reward[1].item<float>(), 1e-7);
  EXPECT_EQ(rd.difference_reward[2].item<float>(), 0.f);
  // The proximity robot chose NOP: its other actions are still rewarded, on the beliefs the step left.
  EXPECT_TRUE(rd.candidate_valid[2][0].item<bool>());
  EXPECT_TRUE(rd.candidate_valid[2][4].item<bool>());
}

// The team's features (docs/design.md#policy-state): each candidate's class-belief entropy H(b_n) / log C, whoever
// observed it, and the legs between the candidates, equal to candidate_legs().
TEST(ClassBelief, EntropyAndLegsInTheStateAreTheTeamsBeliefAndTheCandidateLegs) {
  auto opts = small_env_options(5).include_entropy(true).include_legs(true);
  PerceivedEnv env(opts, env_vae(), 1);
  EXPECT_THROW(env.reset(0, 5), Error);  // the entropy needs a class belief
  env.set_class_belief(hand_belief(0.01));
  env.reset(0, 5);
  // I = 4, D_z = 2: μ 0..7, D 8..11, H 12..15, legs 16..31 (slot i's row at 16 + 4i).
  ASSERT_EQ(env.state_dim(), 32);
  const double prior_entropy = -(0.25 * std::log(0.25) + 0.75 * std::log(0.75)) / std::log(2.0);
  auto check = [&](const char* when) {
    SCOPED_TRACE(when);
    const auto& b = env.batch();
    const auto legs = env.candidate_legs();
    for (int r = 0; r < 3; ++r)
      for (int i = 0; i < 4; ++i) {
        const int64_t n = b.candidate_object[r][i].item<int64_t>();
        if (n < 0) continue;
        const auto p = env.class_log_belief(0)[n].exp();
        const double h = -(p * p.log()).sum().item<double>() / std::log(2.0);
        EXPECT_NEAR(b.state[r][12 + i].item<float>(), h, 1e-6) << "robot " << r << ", slot " << i;
        for (int j = 0; j < 4; ++j)
          EXPECT_EQ(b.state[r][16 + 4 * i + j].item<float>(), legs[r][i][j].item<float>()) << r << " " << i << " " << j;
      }
    return b;
  };
  const auto first = check("at the start");
  EXPECT_NEAR(first.state[1][12].item<float>(), prior_entropy, 1e-6);
  EXPECT_GT(first.state[1][16 + 1].item<float>(), 0.f);  // slot 0 → slot 1 is a real leg
  // The camera observes the lidar's first candidate: the lidar's state shows the entropy the camera's reading left
  // (checked against the filter by check()).
  const int target = static_cast<int>(first.candidate_object[1][0].item<int64_t>());
  const int camera_slot = slot_of(first, 0, target);
  ASSERT_GE(camera_slot, 0);
  env.step(torch::tensor({camera_slot, 1, 0}, torch::kLong));  // the lidar and the proximity robot look elsewhere
  const auto after = check("after the camera's observation");
  const int lidar_slot = slot_of(after, 1, target);
  ASSERT_GE(lidar_slot, 0);
  // (With this untrained M²VAE the reading may as well make the belief less certain: it moved, whichever way.)
  EXPECT_GT(std::abs(after.state[1][12 + lidar_slot].item<float>() - prior_entropy), 0.01);
}
