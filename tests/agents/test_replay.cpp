// Tests of agents/src/replay.cpp, the replay of docs/design.md#dqn: uniform ring buffer, prioritised
// sampling and importance weights, the memory check, shape checks and checkpoints.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "agents/transitions_util.h"
#include "m2as/agents/replay.h"
#include "m2as/core/error.h"
#include "torch_util.h"

using namespace m2as;
using namespace m2as::agents;
using m2as::testing::generator;
using m2as::testing::kA;
using m2as::testing::kS;
using m2as::testing::numbered;
using m2as::testing::values;

namespace {

// `a` saved to bytes and loaded into a fresh buffer of `options`.
ReplayBuffer saved_and_loaded(const ReplayBuffer& a, const ReplayOptions& options) {
  torch::serialize::OutputArchive out;
  a.save(out);
  std::stringstream stream;
  out.save_to(stream);
  ReplayBuffer b(options);
  torch::serialize::InputArchive in;
  in.load_from(stream);
  b.load(in);
  return b;
}

// Σ (observed − expected)² / expected.
double chi_square(const std::vector<int64_t>& counts, const std::vector<double>& p, int64_t n) {
  double chi = 0;
  for (size_t i = 0; i < counts.size(); ++i) {
    const double e = p[i] * n;
    if (e > 0) chi += (counts[i] - e) * (counts[i] - e) / e;
  }
  return chi;
}

// One fixture per concept; each runs on one thread (docs/design.md#numerics).
class UniformReplay : public m2as::testing::OneThread {};
class PrioritizedReplay : public m2as::testing::OneThread {};
class Replay : public m2as::testing::OneThread {};

}  // namespace

TEST_F(UniformReplay, RingOverwritesTheOldestFirst) {
  ReplayBuffer replay(ReplayOptions(4, kS, kA));
  replay.add(numbered(0, 3));
  EXPECT_EQ(replay.size(), 3);
  EXPECT_EQ(replay.next_slot(), 3);
  replay.add(numbered(3, 3));
  EXPECT_EQ(replay.size(), 4);
  EXPECT_EQ(replay.next_slot(), 2);
  EXPECT_EQ(values(replay.get(torch::arange(4)).reward), (std::vector<float>{4, 5, 2, 3}));
  // One add larger than the capacity leaves the same slots as row-by-row adds.
  ReplayBuffer big(ReplayOptions(4, kS, kA));
  big.add(numbered(0, 6));
  EXPECT_EQ(values(big.get(torch::arange(4)).reward), (std::vector<float>{4, 5, 2, 3}));
  EXPECT_EQ(big.next_slot(), 2);
}

TEST_F(UniformReplay, DrawsEveryStoredSlotEquallyOften) {
  ReplayBuffer replay(ReplayOptions(10, kS, kA));
  replay.add(numbered(0, 7));
  auto gen = generator(1);
  std::vector<int64_t> counts(10, 0);
  const int64_t draws = 70000;
  for (int k = 0; k < draws / 100; ++k) {
    auto s = replay.sample(100, gen);
    EXPECT_TRUE(torch::equal(s.weights, torch::ones({100})));
    for (float r : values(s.batch.reward)) ++counts[static_cast<int64_t>(r)];
  }
  for (int i = 7; i < 10; ++i) EXPECT_EQ(counts[i], 0) << "empty slot " << i << " sampled";
  std::vector<double> p(7, 1.0 / 7);
  counts.resize(7);
  // χ² with 6 degrees of freedom: P(χ² > 22.5) = 0.001.
  EXPECT_LT(chi_square(counts, p, draws), 22.5);
}

TEST_F(UniformReplay, SampledFieldsBelongToTheSameTransition) {
  ReplayBuffer replay(ReplayOptions(16, kS, kA));
  replay.add(numbered(0, 16));
  auto s = replay.sample(64, generator(2)).batch;
  auto i = s.reward.to(torch::kLong);
  EXPECT_TRUE(torch::equal(s.state.select(1, 2), s.reward));
  EXPECT_TRUE(torch::equal(s.next_state.select(1, 0), s.reward + 0.5));
  EXPECT_TRUE(torch::equal(s.action, i.remainder(kA)));
  EXPECT_TRUE(torch::equal(s.head, i.remainder(3)));
  EXPECT_TRUE(torch::equal(s.done, (i.remainder(5) == 4).to(torch::kFloat)));
  EXPECT_TRUE(torch::equal(s.next_mask.sum(1), i.remainder(kA) + 1));
  EXPECT_TRUE(torch::equal(s.discount, torch::full({64}, 0.9)));
}

TEST_F(PrioritizedReplay, SamplingFrequenciesAreProportionalToPriorities) {
  ReplayBuffer replay(ReplayOptions(8, kS, kA).prioritized(true).alpha(1.0).eps(1e-6));
  replay.add(numbered(0, 8));
  // p_i = |δ_i| + eps with |δ| = 1..8 (signs must not matter).
  replay.update_priorities(torch::arange(8), torch::tensor({1.f, -2.f, 3.f, -4.f, 5.f, 6.f, -7.f, 8.f}));
  std::vector<double> p(8);
  double total = 0;
  for (int i = 0; i < 8; ++i) total += (p[i] = replay.priority(i));
  for (auto& v : p) v /= total;
  EXPECT_NEAR(replay.priority(3), 4.0 + 1e-6, 1e-12);
  std::vector<int64_t> counts(8, 0);
  auto gen = generator(5);
  const int64_t draws = 100000;
  for (int k = 0; k < draws / 50; ++k)
    for (float r : values(replay.sample(50, gen).batch.reward)) ++counts[static_cast<int64_t>(r)];
  // χ² with 7 degrees of freedom: P(χ² > 24.3) = 0.001 (stratification only lowers it).
  EXPECT_LT(chi_square(counts, p, draws), 24.3);
  EXPECT_GT(counts[7], 6 * counts[0]);
}

TEST_F(PrioritizedReplay, ImportanceWeightsByHandWithLinearBetaAnnealing) {
  auto opts =
      ReplayOptions(8, kS, kA).prioritized(true).alpha(0.5).eps(0.01).beta_start(0.4).beta_end(1.0).beta_steps(10);
  ReplayBuffer replay(opts);
  replay.add(numbered(0, 6));
  const std::vector<float> td{0.5f, 1.f, 2.f, 4.f, 0.1f, 3.f};
  replay.update_priorities(torch::arange(6), torch::tensor(td));
  std::vector<double> p(6);
  double total = 0;
  for (int i = 0; i < 6; ++i) total += (p[i] = std::pow(std::abs(td[i]) + 0.01, 0.5));
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(replay.priority(i), p[i], 1e-12);
  auto gen = generator(9);
  for (int call = 0; call < 3; ++call) {
    const double beta = 0.4 + 0.06 * call;
    EXPECT_NEAR(replay.beta(), beta, 1e-12);
    auto s = replay.sample(32, gen);
    // w_i = (N · P(i))^−β / max_j (N · P(j))^−β, the max over the stored transitions.
    double max_w = 0;
    for (int j = 0; j < 6; ++j) max_w = std::max(max_w, std::pow(6 * p[j] / total, -beta));
    auto idx = s.indices.contiguous();
    auto w = values(s.weights);
    for (int64_t b = 0; b < 32; ++b) {
      const int64_t i = idx[b].item<int64_t>();
      EXPECT_NEAR(w[b], std::pow(6 * p[i] / total, -beta) / max_w, 1e-6) << "slot " << i;
    }
  }
  for (int call = 3; call < 20; ++call) replay.sample(4, gen);
  EXPECT_DOUBLE_EQ(replay.beta(), 1.0);  // annealed, then kept
}

TEST_F(PrioritizedReplay, NewTransitionsGetTheLargestPrioritySeen) {
  ReplayBuffer replay(ReplayOptions(8, kS, kA).prioritized(true).alpha(1.0).eps(0.0 + 1e-6));
  replay.add(numbered(0, 3));
  for (int i = 0; i < 3; ++i) EXPECT_DOUBLE_EQ(replay.priority(i), 1.0);  // the initial max
  replay.update_priorities(torch::tensor({0, 1, 2}), torch::tensor({0.5f, 7.f, 2.f}));
  replay.add(numbered(3, 2));
  EXPECT_NEAR(replay.priority(3), 7.0 + 1e-6, 1e-9);
  EXPECT_NEAR(replay.priority(4), 7.0 + 1e-6, 1e-9);
  EXPECT_NEAR(replay.priority(0), 0.5 + 1e-6, 1e-9);
}

TEST_F(Replay, RefusesMoreThanHalfThePhysicalMemoryNamingTheSize) {
  const auto opts = ReplayOptions(int64_t{1} << 40, 12, 5);
  EXPECT_EQ(ReplayBuffer::bytes_needed(ReplayOptions(10, 12, 5)), 10 * (2 * 12 * 4 + 8 + 8 + 4 + 5 + 4 + 4));
  try {
    ReplayBuffer replay(opts);
    FAIL() << "a 1 TiB-row replay was allocated";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("capacity 1099511627776"), std::string::npos) << what;
    EXPECT_NE(what.find("MiB"), std::string::npos) << what;
    EXPECT_NE(what.find("50%"), std::string::npos) << what;
  }
}

TEST_F(Replay, RejectsTransitionsOfTheWrongShapeNamingTheField) {
  ReplayBuffer replay(ReplayOptions(8, kS, kA));
  auto t = numbered(0, 2);
  t.next_mask = torch::ones({2, kA + 1}, torch::kBool);
  try {
    replay.add(t);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'next_mask'"), std::string::npos) << e.what();
  }
  EXPECT_EQ(replay.size(), 0);
  EXPECT_THROW(replay.sample(4, generator(0)), Error);  // empty
}

TEST_F(Replay, SaveLoadRoundTripIsExactAndOtherSizesAreRefused) {
  auto opts = ReplayOptions(16, kS, kA).prioritized(true).alpha(0.7);
  ReplayBuffer a(opts);
  a.add(numbered(0, 20));
  auto gen = generator(4);
  auto s = a.sample(8, gen);
  a.update_priorities(s.indices, torch::randn({8}));
  auto b = saved_and_loaded(a, opts);
  EXPECT_EQ(b.size(), a.size());
  EXPECT_EQ(b.next_slot(), a.next_slot());
  EXPECT_DOUBLE_EQ(b.beta(), a.beta());
  for (int i = 0; i < 16; ++i) EXPECT_EQ(a.priority(i), b.priority(i));
  auto ga = generator(7), gb = generator(7);
  auto sa = a.sample(32, ga), sb = b.sample(32, gb);
  EXPECT_TRUE(torch::equal(sa.indices, sb.indices));
  EXPECT_TRUE(torch::equal(sa.weights, sb.weights));
  EXPECT_TRUE(torch::equal(sa.batch.state, sb.batch.state));
  EXPECT_TRUE(torch::equal(sa.batch.next_mask, sb.batch.next_mask));
  // Other sizes are refused, naming what differs.
  try {
    saved_and_loaded(a, ReplayOptions(16, kS + 1, kA));
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("state_dim is 3, the replay options say 4"), std::string::npos) << e.what();
  }
}

// With candidate_rewards every row keeps its actions' rewards and validity: sampled with the
// rest of its transition, saved and loaded, and required by add().
TEST_F(Replay, CandidateRewardsTravelWithTheirTransition) {
  auto opts = ReplayOptions(16, kS, kA).candidate_rewards(true);
  ReplayBuffer a(opts);
  auto t = numbered(0, 10);
  // Row i: action a's reward 10 i + a, valid where a <= i % A (the row's next_mask pattern).
  t.candidate_reward = t.reward.unsqueeze(1) * 10 + torch::arange(kA, torch::kFloat).unsqueeze(0);
  t.candidate_valid = t.next_mask.clone();
  a.add(t);
  auto gen = generator(5);
  auto s = a.sample(32, gen);
  ASSERT_TRUE(s.batch.candidate_reward.defined());
  EXPECT_TRUE(torch::equal(s.batch.candidate_reward.select(1, 0), s.batch.reward * 10));
  EXPECT_TRUE(torch::equal(s.batch.candidate_valid, s.batch.next_mask));
  auto b = saved_and_loaded(a, opts);
  auto ga = generator(7), gb = generator(7);
  auto sa = a.sample(16, ga), sb = b.sample(16, gb);
  EXPECT_TRUE(torch::equal(sa.batch.candidate_reward, sb.batch.candidate_reward));
  EXPECT_TRUE(torch::equal(sa.batch.candidate_valid, sb.batch.candidate_valid));
  // A transition without them is refused, naming the field; a replay without the option keeps none.
  try {
    a.add(numbered(20, 2));
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'candidate_reward'"), std::string::npos) << e.what();
  }
  ReplayBuffer plain(ReplayOptions(16, kS, kA));
  plain.add(t);
  EXPECT_FALSE(plain.sample(4, gen).batch.candidate_reward.defined());
}

TEST_F(Replay, CuriosityWindowsTravelWithTheirTransition) {
  const int64_t n = 2, X = 3;
  auto opts = ReplayOptions(16, kS, kA).n_step(n).curiosity_dim(X);
  ReplayBuffer a(opts);
  auto t = numbered(0, 10);
  // Row i's window: observations i + j / 10 at step j, actions (i + j) % A, valid actions all.
  t.curiosity_obs = (t.reward.view({10, 1, 1}) + torch::arange(n + 1, torch::kFloat).view({1, n + 1, 1}) / 10)
                        .expand({10, n + 1, X})
                        .clone();
  t.curiosity_action = (torch::arange(10).view({10, 1}) + torch::arange(n).view({1, n})).remainder(kA);
  t.curiosity_mask = torch::ones({10, n, kA}, torch::kBool);
  a.add(t);
  auto gen = generator(3);
  auto s = a.sample(32, gen);
  ASSERT_TRUE(s.batch.curiosity_obs.defined());
  EXPECT_TRUE(torch::equal(s.batch.curiosity_obs.select(1, 0).select(1, 0), s.batch.reward));
  EXPECT_TRUE(torch::equal(s.batch.curiosity_action.select(1, 0), s.batch.reward.to(torch::kLong).remainder(kA)));
  auto b = saved_and_loaded(a, opts);
  auto ga = generator(7), gb = generator(7);
  auto sa = a.sample(16, ga), sb = b.sample(16, gb);
  EXPECT_TRUE(torch::equal(sa.batch.curiosity_obs, sb.batch.curiosity_obs));
  EXPECT_TRUE(torch::equal(sa.batch.curiosity_action, sb.batch.curiosity_action));
  EXPECT_TRUE(torch::equal(sa.batch.curiosity_mask, sb.batch.curiosity_mask));
  try {  // a row without its window is refused, naming the field
    a.add(numbered(20, 2));
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'curiosity_obs'"), std::string::npos) << e.what();
  }
  EXPECT_GT(ReplayBuffer::bytes_needed(opts), ReplayBuffer::bytes_needed(ReplayOptions(16, kS, kA).n_step(n)));
}
