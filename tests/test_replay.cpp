// Tests of the replay of docs/design.md#dqn: sum tree, uniform ring buffer, prioritised sampling and
// importance weights, n-step returns, the memory check and checkpoints.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <sstream>

#include "m2as/agents/n_step.h"
#include "m2as/agents/replay.h"
#include "m2as/agents/sum_tree.h"
#include "m2as/core/error.h"

using namespace m2as;
using namespace m2as::agents;

namespace {

constexpr int64_t kS = 3, kA = 4;

// n transitions numbered first, first + 1, …: state = (i, i, i), reward = i, action = i % A,
// head = i % 3, next_state = (i + 0.5, …), next_mask = a ≤ i % A, done = (i % 5 == 4).
Transitions numbered(int64_t first, int64_t n) {
  auto i = torch::arange(first, first + n, torch::kFloat);
  auto il = torch::arange(first, first + n, torch::kLong);
  return {i.unsqueeze(1).expand({n, kS}).clone(),
          il.remainder(3),
          il.remainder(kA),
          i.clone(),
          (i + 0.5).unsqueeze(1).expand({n, kS}).clone(),
          torch::arange(kA).unsqueeze(0).le(il.remainder(kA).unsqueeze(1)),
          (il.remainder(5) == 4).to(torch::kFloat),
          torch::full({n}, 0.9)};
}

std::vector<float> values(const torch::Tensor& t) {
  auto c = t.to(torch::kFloat).contiguous();
  return std::vector<float>(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
}

at::Generator generator(uint64_t seed) { return at::make_generator<at::CPUGeneratorImpl>(seed); }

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
class OneThread : public ::testing::Test {
 protected:
  void SetUp() override { torch::set_num_threads(1); }
};
class SumTreeTest : public OneThread {};
class UniformReplay : public OneThread {};
class PrioritizedReplay : public OneThread {};
class Replay : public OneThread {};
class NStepReturns : public OneThread {};

}  // namespace

TEST_F(SumTreeTest, TotalsAndPrefixSearch) {
  SumTree tree(5);  // not a power of two: 8 leaves inside
  const double p[] = {1, 2, 3, 4};
  for (int i = 0; i < 4; ++i) tree.set(i, p[i]);
  EXPECT_DOUBLE_EQ(tree.total(), 10.0);
  EXPECT_DOUBLE_EQ(tree.min(), 1.0);
  // Leaf i holds the prefixes [Σ_{j<i} p_j, Σ_{j≤i} p_j).
  EXPECT_EQ(tree.find(0.0), 0);
  EXPECT_EQ(tree.find(0.999), 0);
  EXPECT_EQ(tree.find(1.0), 1);
  EXPECT_EQ(tree.find(2.999), 1);
  EXPECT_EQ(tree.find(3.0), 2);
  EXPECT_EQ(tree.find(5.999), 2);
  EXPECT_EQ(tree.find(6.0), 3);
  EXPECT_EQ(tree.find(9.999), 3);
  EXPECT_EQ(tree.find(10.0), 3);  // clamped below the total: never the empty leaf 4
  EXPECT_EQ(tree.find(-1.0), 0);
  tree.set(1, 0.5);
  EXPECT_DOUBLE_EQ(tree.total(), 8.5);
  EXPECT_DOUBLE_EQ(tree.min(), 0.5);
  EXPECT_EQ(tree.find(1.4), 1);
  EXPECT_EQ(tree.find(1.5), 2);
  EXPECT_DOUBLE_EQ(tree.get(2), 3.0);
  EXPECT_DOUBLE_EQ(tree.get(4), 0.0);
  EXPECT_THROW(tree.set(5, 1.0), Error);
  EXPECT_THROW(tree.set(0, -1.0), Error);
}

TEST_F(SumTreeTest, NeverFindsAZeroPriorityLeaf) {
  SumTree tree(4);
  tree.set(1, 5.0);
  for (double prefix : {0.0, 2.5, 4.999999, 5.0, 7.0}) EXPECT_EQ(tree.find(prefix), 1) << prefix;
}

TEST_F(SumTreeTest, RepeatedUpdatesDoNotDrift) {
  SumTree tree(1000);
  std::vector<double> leaf(1000, 0.0);
  auto gen = generator(3);
  auto idx = at::randint(1000, {20000}, gen, torch::kLong);
  auto val = at::rand({20000}, gen, torch::kDouble);
  for (int64_t k = 0; k < 20000; ++k) {
    const int64_t i = idx[k].item<int64_t>();
    leaf[i] = val[k].item<double>() * 1e3;
    tree.set(i, leaf[i]);
  }
  double sum = 0;
  for (double v : leaf) sum += v;
  EXPECT_NEAR(tree.total(), sum, 1e-9 * sum);
}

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
  torch::serialize::OutputArchive out;
  a.save(out);
  std::stringstream stream;
  out.save_to(stream);
  ReplayBuffer b(opts);
  torch::serialize::InputArchive in;
  in.load_from(stream);
  b.load(in);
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
  ReplayBuffer c(ReplayOptions(16, kS + 1, kA));
  torch::serialize::InputArchive again;
  stream.seekg(0);
  again.load_from(stream);
  try {
    c.load(again);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("state_dim is 3, the replay options say 4"), std::string::npos) << e.what();
  }
}

TEST_F(NStepReturns, ThreeStepByHandWithAnEpisodeEndingMidway) {
  const double g = 0.5;
  NStepAccumulator acc(3, g);
  // Steps t = 0..4 with rewards 1..5; the episode ends at t = 4. Then t = 5 of a new episode.
  auto step = [&](int t, bool done) {
    Transitions x = numbered(t, 1);
    x.reward = torch::tensor({float(t + 1)});
    x.done = torch::tensor({done ? 1.f : 0.f});
    return acc.push(x);
  };
  EXPECT_EQ(step(0, false).size(), 0);
  EXPECT_EQ(step(1, false).size(), 0);
  auto r2 = step(2, false);  // completes t = 0
  ASSERT_EQ(r2.size(), 1);
  EXPECT_FLOAT_EQ(r2.reward.item<float>(), 1 + g * 2 + g * g * 3);
  EXPECT_FLOAT_EQ(r2.discount.item<float>(), g * g * g);
  EXPECT_EQ(r2.done.item<float>(), 0.f);
  EXPECT_EQ(r2.state[0][0].item<float>(), 0.f);
  EXPECT_EQ(r2.action.item<int64_t>(), 0);
  EXPECT_EQ(r2.next_state[0][0].item<float>(), 2.5f);  // s_3 = next state of t = 2
  auto r3 = step(3, false);                            // completes t = 1
  ASSERT_EQ(r3.size(), 1);
  EXPECT_FLOAT_EQ(r3.reward.item<float>(), 2 + g * 3 + g * g * 4);
  EXPECT_EQ(r3.next_state[0][0].item<float>(), 3.5f);
  auto r4 = step(4, true);  // terminal: flushes t = 2, 3, 4
  ASSERT_EQ(r4.size(), 3);
  EXPECT_EQ(values(r4.state.select(1, 0)), (std::vector<float>{2, 3, 4}));
  const auto R = values(r4.reward);
  EXPECT_FLOAT_EQ(R[0], 3 + g * 4 + g * g * 5);
  EXPECT_FLOAT_EQ(R[1], 4 + g * 5);
  EXPECT_FLOAT_EQ(R[2], 5);
  EXPECT_EQ(values(r4.discount), (std::vector<float>{0.125f, 0.25f, 0.5f}));
  EXPECT_EQ(values(r4.done), (std::vector<float>{1, 1, 1}));
  EXPECT_EQ(values(r4.next_state.select(1, 0)), (std::vector<float>{4.5f, 4.5f, 4.5f}));
  EXPECT_TRUE(torch::equal(r4.next_mask, numbered(4, 1).next_mask.expand({3, kA})));
  EXPECT_EQ(acc.pending(), 0);
  // A new episode that is cut off (no terminal): flush bootstraps from the last next state.
  EXPECT_EQ(step(5, false).size(), 0);
  auto f = acc.flush();
  ASSERT_EQ(f.size(), 1);
  EXPECT_FLOAT_EQ(f.reward.item<float>(), 6);
  EXPECT_FLOAT_EQ(f.discount.item<float>(), 0.5f);
  EXPECT_EQ(f.done.item<float>(), 0.f);
  EXPECT_EQ(acc.flush().size(), 0);
}

TEST_F(NStepReturns, ConsecutiveRowsAtOnceEqualRowByRow) {
  NStepAccumulator one(2, 0.9), many(2, 0.9);
  auto steps = numbered(0, 7);  // done at t = 4
  std::vector<Transitions> parts;
  for (int t = 0; t < 7; ++t) parts.push_back(one.push(steps.index_select(torch::tensor({int64_t{t}}))));
  auto a = cat(parts), b = many.push(steps);
  ASSERT_EQ(a.size(), 6);  // t = 0..2, t = 3 and 4 flushed by the terminal, t = 5
  EXPECT_TRUE(torch::equal(a.reward, b.reward));
  EXPECT_TRUE(torch::equal(a.state, b.state));
  EXPECT_TRUE(torch::equal(a.discount, b.discount));
  EXPECT_TRUE(torch::equal(a.done, b.done));
  EXPECT_EQ(values(a.state.select(1, 0)), (std::vector<float>{0, 1, 2, 3, 4, 5}));
  EXPECT_FLOAT_EQ(values(a.reward)[0], 0 + 0.9f * 1);
  // n = 1 passes every transition through with discount γ.
  NStepAccumulator single(1, 0.9);
  auto c = single.push(steps);
  EXPECT_EQ(c.size(), 7);
  EXPECT_TRUE(torch::equal(c.reward, steps.reward));
  EXPECT_TRUE(torch::equal(c.next_state, steps.next_state));
  EXPECT_TRUE(torch::allclose(c.discount, torch::full({7}, 0.9)));
}
