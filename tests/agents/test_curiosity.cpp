// Tests of agents/src/curiosity.cpp, curiosity as a reward (docs/design.md#curiosity): running moments, the
// normalised m-step intrinsic return by hand, boredom in miniature (the reward of a transition falls as the ICM trains
// on it), bit-exact save and load, refusals that change nothing.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <sstream>
#include <vector>

#include "m2as/agents/curiosity.h"
#include "m2as/core/error.h"
#include "torch_util.h"

using namespace m2as;
using namespace m2as::agents;
using m2as::testing::same;
using m2as::testing::snapshot;

namespace {
class CuriosityTest : public m2as::testing::OneThread {};

constexpr int64_t kX = 5, kA = 4, kM = 3;

CuriosityOptions options(uint64_t seed = 1) {
  return CuriosityOptions(torch_modules::ICMOptions(kX, kA, kM).feature_dim(8).encoder_hidden({16}).eta(0.5))
      .seed(seed)
      .batch_size(8);
}

// B rows with n-step windows whose row b sums m_b = 1 + b % n steps; observations, heads and actions from `seed`.
Transitions windows(int64_t B, int64_t n, uint64_t seed) {
  auto gen = m2as::testing::generator(seed);
  Transitions t;
  t.state = torch::zeros({B, 1});
  t.head = at::randint(kM, {B}, gen, torch::kLong);
  t.reward = torch::zeros({B});
  t.curiosity_obs = at::randn({B, n + 1, kX}, gen);
  t.curiosity_action = at::randint(kA, {B, n}, gen, torch::kLong);
  t.curiosity_mask = torch::ones({B, n, kA}, torch::kBool);
  for (int64_t b = 0; b < B; ++b)
    for (int64_t j = 1 + b % n; j < n; ++j) {
      t.curiosity_action[b][j] = -1;
      t.curiosity_mask[b][j].fill_(false);
      t.curiosity_obs[b][j + 1].zero_();
    }
  return t;
}
}  // namespace

TEST_F(CuriosityTest, RunningMomentsEqualTheMomentsOfEverythingAdded) {
  RunningMoments m;
  auto a = torch::randn({7}), b = torch::randn({1}) + 3, c = torch::randn({30}) * 2;
  m.add(a);
  m.add(b);
  m.add(torch::zeros({0}));
  m.add(c);
  const auto all = torch::cat({a, b, c}).to(torch::kDouble);
  EXPECT_EQ(m.count(), 38);
  EXPECT_NEAR(m.mean(), all.mean().item<double>(), 1e-12);
  EXPECT_NEAR(m.variance(), all.var(/*unbiased=*/false).item<double>(), 1e-10);
  RunningMoments back;
  back.set_state(m.state());
  EXPECT_EQ(back.count(), 38);
  EXPECT_EQ(back.variance(), m.variance());
  EXPECT_THROW(back.set_state(torch::tensor({-1.0, 0.0, 0.0}, torch::kDouble)), Error);
}

TEST_F(CuriosityTest, TheIntrinsicReturnIsTheDiscountedSumOfNormalisedStepRewards) {
  Curiosity c(options());
  const auto batch = windows(6, 3, 2);
  const auto r = c.step_rewards(batch);  // raw, [B, n], 0 after a row's steps
  ASSERT_EQ(r.sizes(), (std::vector<int64_t>{6, 3}));
  for (int64_t b = 0; b < 6; ++b)
    for (int64_t j = 1 + b % 3; j < 3; ++j) EXPECT_EQ(r[b][j].item<float>(), 0.f);
  EXPECT_EQ(c.moments().count(), 0);  // step_rewards does not move the moments
  const double gamma = 0.9;
  const auto ret = c.intrinsic_returns(batch, gamma);
  // The moments took the batch's 1 + 2 + 3 + 1 + 2 + 3 = 12 valid step rewards; the scale is η / σ.
  ASSERT_EQ(c.moments().count(), 12);
  std::vector<double> valid;
  for (int64_t b = 0; b < 6; ++b)
    for (int64_t j = 0; j < 1 + b % 3; ++j) valid.push_back(r[b][j].item<double>());
  double mean = 0, var = 0;
  for (double v : valid) mean += v / 12;
  for (double v : valid) var += (v - mean) * (v - mean) / 12;
  const double scale = 0.5 / std::sqrt(var);
  EXPECT_NEAR(c.reward_scale(), scale, 1e-6 * scale);
  for (int64_t b = 0; b < 6; ++b) {
    double want = 0, g = 1;
    for (int64_t j = 0; j < 1 + b % 3; ++j, g *= gamma) want += g * r[b][j].item<double>();
    EXPECT_NEAR(ret[b].item<double>(), scale * want, 1e-5) << b;
  }
  // Without normalisation the return is the raw discounted sum, and the scale stays 1.
  Curiosity raw(options().normalize(false));
  const auto raw_ret = raw.intrinsic_returns(batch, gamma);
  EXPECT_EQ(raw.reward_scale(), 1.0);
  EXPECT_NEAR(raw_ret[0].item<double>(), raw.step_rewards(batch)[0][0].item<double>(), 1e-7);
}

TEST_F(CuriosityTest, ATransitionBoresTheModuleAsItTrainsOnIt) {
  Curiosity c(options().normalize(false));
  const auto batch = windows(8, 1, 4);
  const double before = c.step_rewards(batch).mean().item<double>();
  for (int u = 0; u < 300; ++u) c.update(batch);
  const double after = c.step_rewards(batch).mean().item<double>();
  EXPECT_GT(before, 0);
  EXPECT_LT(after, 0.05 * before) << "before " << before << ", after " << after;
  EXPECT_EQ(c.updates(), 300);
}

TEST_F(CuriosityTest, SaveAndLoadContinueBitForBit) {
  Curiosity a(options(3));
  const auto batch = windows(8, 2, 5);
  for (int u = 0; u < 3; ++u) a.update(batch);
  a.intrinsic_returns(batch, 0.9);
  torch::serialize::OutputArchive out;
  a.save(out);
  std::ostringstream bytes;
  out.save_to(bytes);
  Curiosity b(options(99));  // another seed: everything comes from the archive
  torch::serialize::InputArchive in;
  std::istringstream is(bytes.str());
  in.load_from(is);
  b.load(in);
  EXPECT_TRUE(same(snapshot(a.module()), snapshot(b.module())));
  EXPECT_EQ(b.moments().count(), a.moments().count());
  EXPECT_EQ(b.updates(), 3);
  // The next update, the next intrinsic returns and the next replay draw are the same.
  a.update(batch);
  b.update(batch);
  EXPECT_TRUE(same(snapshot(a.module()), snapshot(b.module())));
  EXPECT_TRUE(torch::equal(a.intrinsic_returns(batch, 0.9), b.intrinsic_returns(batch, 0.9)));
  EXPECT_TRUE(torch::equal(at::randint(100, {4}, a.generator()), at::randint(100, {4}, b.generator())));
  // An archive of another size is refused, naming the key that sets it.
  Curiosity other(CuriosityOptions(torch_modules::ICMOptions(kX, kA, kM).feature_dim(4)));
  std::istringstream is2(bytes.str());
  torch::serialize::InputArchive in2;
  in2.load_from(is2);
  try {
    other.load(in2);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("curiosity."), std::string::npos) << e.what();
  }
}

TEST_F(CuriosityTest, ANonFiniteLossChangesNothing) {
  Curiosity c(options());
  auto batch = windows(4, 1, 6);
  const auto before = snapshot(c.module());
  batch.curiosity_obs[0][1][0] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(c.update(batch), Error);
  EXPECT_TRUE(same(before, snapshot(c.module())));
  EXPECT_EQ(c.updates(), 0);
  // A batch without windows is refused by name.
  Transitions plain;
  plain.state = torch::zeros({2, 1});
  plain.head = torch::zeros({2}, torch::kLong);
  EXPECT_THROW(c.step_rewards(plain), Error);
}
