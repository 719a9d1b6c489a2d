// Tests of agents/src/dqn_agent.cpp, the DQN agent of docs/design.md#dqn: ε schedules, masks in acting and in
// targets, Double-DQN targets and the Huber loss by hand, target updates, NaN, gradient
// clipping, agent checkpoints, and a small contextual bandit.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <chrono>
#include <cmath>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "m2as/agents/dqn_agent.h"
#include "m2as/agents/joint_transitions.h"
#include "m2as/agents/policy.h"
#include "m2as/agents/replay.h"
#include "m2as/core/error.h"
#include "m2as/torch_modules/multi_head_dqn.h"
#include "torch_util.h"

using namespace m2as;
using namespace m2as::agents;
using m2as::testing::generator;
using m2as::testing::same;
using m2as::testing::snapshot;

namespace {

class EpsilonScheduleTest : public m2as::testing::OneThread {};
class DQNTargets : public m2as::testing::OneThread {};
class DQNAgentTest : public m2as::testing::OneThread {};
class DQNConvergence : public m2as::testing::OneThread {};

// Head m of a network without hidden layers is one Linear S → A: Q = W s + b.
void set_head(const torch_modules::MultiHeadDQN& net, int64_t m, const std::vector<std::vector<float>>& w,
              const std::vector<float>& b) {
  torch::NoGradGuard no_grad;
  auto linear = net->head(m)->ptr(0)->as<torch::nn::Linear>();
  for (size_t i = 0; i < w.size(); ++i) linear->weight[i].copy_(torch::tensor(w[i]));
  linear->bias.copy_(torch::tensor(b));
}

// A random batch of transitions of state size S with A actions and M heads.
Transitions random_batch(int64_t B, int64_t S, int64_t A, int64_t M, uint64_t seed) {
  auto gen = generator(seed);
  auto mask = at::rand({B, A}, gen) < 0.7;
  mask.select(1, A - 1).fill_(true);  // NOP is always valid
  return {at::randn({B, S}, gen),
          at::randint(M, {B}, gen, torch::kLong),
          at::randint(A, {B}, gen, torch::kLong),
          at::randn({B}, gen),
          at::randn({B, S}, gen),
          mask,
          (at::rand({B}, gen) < 0.2).to(torch::kFloat),
          torch::full({B}, 0.95)};
}

DQNAgentOptions small_agent(uint64_t seed = 0) {
  return DQNAgentOptions(torch_modules::MultiHeadDQNOptions(6, 4, 3).trunk_hidden({16}).head_hidden({8})).seed(seed);
}

// `from` saved to bytes and loaded into `to` (throws what DQNAgent::load throws).
void load_saved(const DQNAgent& from, DQNAgent& to) {
  torch::serialize::OutputArchive out;
  from.save(out);
  std::stringstream stream;
  out.save_to(stream);
  torch::serialize::InputArchive archive;
  archive.load_from(stream);
  to.load(archive);
}

// Stores one-step bandit transitions (terminal, no next state) of the rows `in` with actions `a`.
void add_one_step(ReplayBuffer& replay, const PolicyInput& in, const torch::Tensor& a, const torch::Tensor& reward) {
  const int64_t B = in.state.size(0);
  replay.add({in.state, in.head, a, reward, torch::zeros_like(in.state), torch::ones_like(in.mask), torch::ones({B}),
              torch::Tensor()});
}

}  // namespace

// ---- ε schedule ----

TEST_F(EpsilonScheduleTest, LinearAndExponentialValues) {
  auto linear = EpsilonSchedule().start(1.0).end(0.01).steps(100);
  EXPECT_DOUBLE_EQ(linear.value(0), 1.0);
  EXPECT_DOUBLE_EQ(linear.value(50), 0.505);
  EXPECT_DOUBLE_EQ(linear.value(25), 1.0 - 0.99 * 0.25);
  EXPECT_DOUBLE_EQ(linear.value(100), 0.01);
  EXPECT_DOUBLE_EQ(linear.value(10000), 0.01);
  auto geometric = EpsilonSchedule().start(1.0).end(0.01).steps(100).decay(EpsilonDecay::kExponential);
  EXPECT_DOUBLE_EQ(geometric.value(0), 1.0);
  EXPECT_NEAR(geometric.value(50), 0.1, 1e-12);
  EXPECT_NEAR(geometric.value(25), std::pow(0.01, 0.25), 1e-12);
  EXPECT_NEAR(geometric.value(100), 0.01, 1e-12);
  EXPECT_NEAR(geometric.value(500), 0.01, 1e-12);
}

TEST_F(EpsilonScheduleTest, AgentAdvancesItsClockByTheRowsActedOn) {
  DQNAgent agent(small_agent().epsilon(EpsilonSchedule().start(1.0).end(0.0).steps(100)));
  PolicyInput in{torch::randn({10, 6}), torch::zeros({10}, torch::kLong), torch::ones({10, 4}, torch::kBool)};
  EXPECT_DOUBLE_EQ(agent.epsilon(), 1.0);
  agent.act(in);
  agent.act(in);
  EXPECT_EQ(agent.decisions(), 20);
  EXPECT_DOUBLE_EQ(agent.epsilon(), 0.8);
  agent.greedy(in);
  agent.act(in, 0.5);
  EXPECT_EQ(agent.decisions(), 20);  // an explicit ε does not advance the schedule
}

// ---- acting under masks ----

TEST_F(DQNAgentTest, MaskedActionsAreNeverChosenGreedilyOrAtRandom) {
  DQNAgent agent(small_agent(3));
  // Make action 0 the best everywhere, then forbid it in most rows.
  {
    torch::NoGradGuard no_grad;
    for (int64_t m = 0; m < 3; ++m) agent.online()->head(m)->ptr(1)->as<torch::nn::Linear>()->bias[0].fill_(100.0);
  }
  auto gen = generator(11);
  const int64_t B = 2000;
  for (double eps : {0.0, 0.3, 1.0}) {
    for (int call = 0; call < 10; ++call) {
      auto mask = at::rand({B, 4}, gen) < 0.4;
      mask.select(1, 0).fill_(false);
      mask.select(1, 3).logical_or_(mask.sum(1) == 0);  // at least one valid action
      PolicyInput in{at::randn({B, 6}, gen), at::randint(3, {B}, gen, torch::kLong), mask};
      auto a = agent.act(in, eps);
      EXPECT_TRUE(mask.gather(1, a.unsqueeze(1)).all().item<bool>()) << "ε = " << eps;
    }
  }
  // With ε = 1 the valid actions of a row are equally likely.
  auto mask = torch::tensor({true, false, true, true}).expand({30000, 4}).clone();
  PolicyInput in{torch::zeros({30000, 6}), torch::zeros({30000}, torch::kLong), mask};
  auto counts = torch::bincount(agent.act(in, 1.0), {}, 4);
  EXPECT_EQ(counts[1].item<int64_t>(), 0);
  for (int a : {0, 2, 3}) EXPECT_NEAR(counts[a].item<int64_t>(), 10000, 400) << a;  // ~5 sd
  // With ε = 0 the greedy action is the best valid one: action 0 where it is allowed.
  EXPECT_TRUE(torch::equal(agent.act(in, 0.0), torch::zeros({30000}, torch::kLong)));
}

TEST_F(DQNAgentTest, ARowWithoutAValidActionIsAnError) {
  DQNAgent agent(small_agent());
  auto mask = torch::ones({3, 4}, torch::kBool);
  mask[1].fill_(false);
  PolicyInput in{torch::randn({3, 6}), torch::zeros({3}, torch::kLong), mask};
  try {
    agent.act(in, 0.1);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("row 1 has no valid action"), std::string::npos) << e.what();
  }
  EXPECT_THROW(
      agent.act(PolicyInput{torch::randn({3, 6}), torch::zeros({3}, torch::kLong), torch::ones({3, 5}, torch::kBool)},
                0.1),
      Error);
}

// ---- targets and loss by hand ----

namespace {

// S = 2, A = 3, M = 2, no hidden layers: every Q-value is set by hand.
//   online head 0: Q = (s0, s1, s0 + s1)           target head 0: Q = (2 s0, 2 s1, 0.5)
//   online head 1: Q = (−s0, −s1, 0.5)             target head 1: Q = (1, s0, s1)
DQNAgent hand_agent(bool double_dqn) {
  DQNAgent agent(DQNAgentOptions(torch_modules::MultiHeadDQNOptions(2, 3, 2).trunk_hidden({}).head_hidden({}))
                     .double_dqn(double_dqn)
                     .gamma(0.9));
  set_head(agent.online(), 0, {{1, 0}, {0, 1}, {1, 1}}, {0, 0, 0});
  set_head(agent.online(), 1, {{-1, 0}, {0, -1}, {0, 0}}, {0, 0, 0.5});
  set_head(agent.target(), 0, {{2, 0}, {0, 2}, {0, 0}}, {0, 0, 0.5});
  set_head(agent.target(), 1, {{0, 0}, {1, 0}, {0, 1}}, {1, 0, 0});
  return agent;
}

Transitions hand_batch() {
  Transitions b;
  b.state = torch::tensor({{0.5f, 0.f}, {0.f, 2.f}, {1.f, 1.f}, {-1.f, 0.f}, {3.f, 0.f}, {0.f, 0.f}});
  b.head = torch::tensor({0, 0, 1, 1, 0, 1}, torch::kLong);
  b.action = torch::tensor({0, 1, 2, 0, 0, 1}, torch::kLong);
  b.reward = torch::tensor({1.f, 0.f, 3.f, -1.f, 2.f, 0.5f});
  b.next_state = torch::tensor({{1.f, 2.f}, {1.f, 2.f}, {1.f, 2.f}, {-3.f, 1.f}, {1.f, 2.f}, {-3.f, 1.f}});
  b.next_mask = torch::tensor({{true, true, true},     // argmax_online = 2
                               {true, true, false},    // the online best (2) is invalid → 1
                               {true, true, true},     // terminal
                               {true, false, true},    // head 1: online (3, −1, .5) → 0
                               {false, false, false},  // no valid action: terminal
                               {false, true, true}});  // head 1: online valid (−1, .5) → 2
  b.done = torch::tensor({0.f, 0.f, 1.f, 0.f, 0.f, 0.f});
  b.discount = torch::tensor({0.9f, 0.5f, 0.9f, 0.9f, 0.9f, 0.125f});
  return b;
}

}  // namespace

TEST_F(DQNTargets, DoubleDqnBootstrapsTheTargetAtTheOnlineValidArgmax) {
  auto agent = hand_agent(true);
  auto y = agent.targets(hand_batch());
  ASSERT_EQ(y.sizes(), (std::vector<int64_t>{6}));
  EXPECT_FLOAT_EQ(y[0].item<float>(), 1 + 0.9f * 0.5f);      // target head 0 at a* = 2: 0.5
  EXPECT_FLOAT_EQ(y[1].item<float>(), 0 + 0.5f * 4.f);       // a* = 1 (2 masked): 2 · s1 = 4
  EXPECT_FLOAT_EQ(y[2].item<float>(), 3.f);                  // done
  EXPECT_FLOAT_EQ(y[3].item<float>(), -1 + 0.9f * 1.f);      // target head 1 at a* = 0: 1
  EXPECT_FLOAT_EQ(y[4].item<float>(), 2.f);                  // no valid next action
  EXPECT_FLOAT_EQ(y[5].item<float>(), 0.5f + 0.125f * 1.f);  // a* = 2: s1 = 1
}

TEST_F(DQNTargets, WithoutDoubleDqnTheTargetsValidMaximumIsUsed) {
  auto agent = hand_agent(false);
  auto y = agent.targets(hand_batch());
  EXPECT_FLOAT_EQ(y[0].item<float>(), 1 + 0.9f * 4.f);  // max (2, 4, .5)
  EXPECT_FLOAT_EQ(y[1].item<float>(), 0 + 0.5f * 4.f);  // max over valid (2, 4)
  EXPECT_FLOAT_EQ(y[2].item<float>(), 3.f);
  EXPECT_FLOAT_EQ(y[3].item<float>(), -1 + 0.9f * 1.f);  // max over valid (1, ·, 1)
  EXPECT_FLOAT_EQ(y[4].item<float>(), 2.f);
  EXPECT_FLOAT_EQ(y[5].item<float>(), 0.5f + 0.125f * 1.f);  // max over valid (·, −3, 1)
}

TEST_F(DQNTargets, MissingDiscountMeansOneStepGamma) {
  auto agent = hand_agent(true);
  auto b = hand_batch();
  b.discount = torch::Tensor();
  EXPECT_FLOAT_EQ(agent.targets(b)[1].item<float>(), 0.9f * 4.f);
}

TEST_F(DQNTargets, HuberLossWeightedByImportanceWeightsAndTdErrorsByHand) {
  auto agent = hand_agent(true);
  auto b = hand_batch();
  // Q(s, a) by hand: head 0 (s0, s1, s0+s1), head 1 (−s0, −s1, .5).
  const float q[] = {0.5f, 2.f, 0.5f, 1.f, 3.f, -0.f};
  const float y[] = {1.45f, 2.f, 3.f, -0.1f, 2.f, 0.625f};
  const float w[] = {1.f, 0.5f, 0.25f, 1.f, 0.8f, 0.1f};
  double expected = 0;
  for (int i = 0; i < 6; ++i) {
    const double d = y[i] - q[i];
    expected += w[i] * (std::abs(d) <= 1 ? 0.5 * d * d : std::abs(d) - 0.5);
  }
  expected /= 6;
  auto result = agent.update(b, torch::tensor({1.f, 0.5f, 0.25f, 1.f, 0.8f, 0.1f}));
  EXPECT_NEAR(result.loss, expected, 1e-6);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(result.td_errors[i].item<float>(), y[i] - q[i], 1e-6) << i;
  double mean_abs = 0, mean_q = 0;
  for (int i = 0; i < 6; ++i) mean_abs += std::abs(y[i] - q[i]) / 6, mean_q += q[i] / 6.0;
  EXPECT_NEAR(result.mean_abs_td, mean_abs, 1e-6);
  EXPECT_NEAR(result.mean_q, mean_q, 1e-6);
  EXPECT_EQ(agent.updates(), 1);
}

// ---- value decomposition (VDN) by hand ----

TEST_F(DQNTargets, TeamCodesRoundTripAndMarkRobotsThatDoNotAct) {
  const auto values = torch::tensor({{0, 2, -1}, {-1, -1, -1}, {3, 0, 1}}, torch::kLong);
  const auto codes = encode_team(values, 5);
  EXPECT_EQ(codes[0].item<int64_t>(), 1 + 3 * 5 + 0 * 25);
  EXPECT_EQ(codes[1].item<int64_t>(), 0);
  EXPECT_TRUE(torch::equal(decode_team(codes, 3, 5), values));
}

// Four worlds of K = 2 robots from the rows of hand_batch: world 0 (rows 0, 3), world 1 (row 1; robot 1 does not
// act), world 2 (rows 4, 5), world 3 (rows 0, 1, ended). Per robot, the hand values of the tests above:
//   row 0: Q 0.5, bootstrap 0.5; row 1: Q 2, bootstrap 4; row 3: Q 1, bootstrap 1; row 4: Q 3, no next action;
//   row 5: Q 0, bootstrap 1.
TEST_F(DQNTargets, VdnTrainsTheSumOfTheRobotsQOnTheTeamsTarget) {
  DQNAgent agent(DQNAgentOptions(torch_modules::MultiHeadDQNOptions(2, 3, 2).trunk_hidden({}).head_hidden({}))
                     .gamma(0.9)
                     .vdn_robots(2));
  auto hand = hand_agent(true);
  for (const auto& [from, to] : {std::pair{hand.online(), agent.online()}, std::pair{hand.target(), agent.target()}}) {
    torch::NoGradGuard no_grad;
    auto src = from->parameters(), dst = to->parameters();
    for (size_t i = 0; i < src.size(); ++i) dst[i].copy_(src[i]);
  }
  const auto rows_of_hand = torch::tensor({0, 3, 1, 4, 5, 0, 1}, torch::kLong);
  auto t = hand_batch().index_select(rows_of_hand);
  t.discount = torch::Tensor();
  t.reward = torch::tensor({2.f, 2.f, -1.f, 0.5f, 0.5f, 0.7f, 0.7f});  // each world's team reward on its rows
  const auto rows = torch::tensor({0, 1, 2, 4, 5, 6, 7}, torch::kLong);
  const auto ended = torch::tensor({false, false, false, false, false, true, true});
  torch::Tensor worlds;
  auto team = join_team(t, rows, 2, 2, ended, &worlds);
  ASSERT_EQ(team.size(), 4);
  EXPECT_TRUE(torch::equal(worlds, torch::tensor({0, 1, 2, 3}, torch::kLong)));
  EXPECT_TRUE(torch::equal(team.state[1], torch::tensor({0.f, 2.f, 0.f, 0.f})));
  EXPECT_TRUE(torch::equal(decode_team(team.head, 2, 3)[1], torch::tensor({0, -1}, torch::kLong)));
  EXPECT_TRUE(torch::equal(decode_team(team.action, 2, 4)[0], torch::tensor({0, 0}, torch::kLong)));
  EXPECT_FALSE(team.next_mask[1].slice(0, 3, 6).any().item<bool>());
  EXPECT_TRUE(torch::equal(team.reward, torch::tensor({2.f, -1.f, 0.5f, 0.7f})));
  EXPECT_TRUE(torch::equal(team.done, torch::tensor({0.f, 0.f, 0.f, 1.f})));
  team.discount = torch::tensor({0.9f, 0.5f, 0.125f, 0.9f});
  const float y[] = {2 + 0.9f * (0.5f + 1.f), -1 + 0.5f * 4.f, 0.5f + 0.125f * (0.f + 1.f), 0.7f};
  const float q[] = {0.5f + 1.f, 2.f, 3.f + 0.f, 0.5f + 2.f};
  const auto targets = agent.targets(team);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(targets[i].item<float>(), y[i], 1e-6) << i;
  double loss = 0;
  for (int i = 0; i < 4; ++i) {
    const double d = y[i] - q[i];
    loss += (std::abs(d) <= 1 ? 0.5 * d * d : std::abs(d) - 0.5) / 4;
  }
  const auto result = agent.update(team);
  EXPECT_NEAR(result.loss, loss, 1e-6);
  EXPECT_NEAR(result.mean_q, (q[0] + q[1] + q[2] + q[3]) / 4, 1e-6);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(result.td_errors[i].item<float>(), y[i] - q[i], 1e-6) << i;
  // A per-robot batch is not a team batch.
  EXPECT_THROW(agent.update(hand_batch()), Error);
}

// ---- training steps and the target network ----

TEST_F(DQNAgentTest, ATrainingStepChangesTheOnlineNetButNotTheTarget) {
  DQNAgent agent(small_agent(1).target_update_every(100));
  auto online = snapshot(agent.online()), target = snapshot(agent.target());
  EXPECT_TRUE(same(online, target));  // the target starts as a copy
  agent.update(random_batch(32, 6, 4, 3, 5));
  EXPECT_FALSE(same(snapshot(agent.online()), online));
  EXPECT_TRUE(same(snapshot(agent.target()), target));
  for (const auto& p : agent.target()->parameters()) EXPECT_FALSE(p.requires_grad());
}

TEST_F(DQNAgentTest, HardTargetCopyAfterEveryCUpdates) {
  DQNAgent agent(small_agent(2).target_update_every(3));
  const auto initial = snapshot(agent.target());
  for (int k = 1; k <= 7; ++k) {
    agent.update(random_batch(16, 6, 4, 3, 100 + k));
    if (k % 3 == 0) {
      EXPECT_TRUE(same(snapshot(agent.target()), snapshot(agent.online()))) << "after update " << k;
    } else {
      EXPECT_FALSE(same(snapshot(agent.target()), snapshot(agent.online()))) << "after update " << k;
    }
    if (k < 3) {
      EXPECT_TRUE(same(snapshot(agent.target()), initial)) << "after update " << k;
    }
  }
}

TEST_F(DQNAgentTest, PolyakAveragingByHand) {
  DQNAgent agent(small_agent(4).target_update(TargetUpdate::kPolyak).tau(0.1));
  {
    torch::NoGradGuard no_grad;  // make target and online differ first
    for (auto& p : agent.target()->parameters()) p.add_(0.05);
  }
  const auto before = snapshot(agent.target());
  agent.update(random_batch(16, 6, 4, 3, 8));
  const auto online = snapshot(agent.online()), after = snapshot(agent.target());
  for (size_t i = 0; i < before.size(); ++i)
    EXPECT_TRUE(torch::allclose(after[i], 0.9 * before[i] + 0.1 * online[i], 1e-6, 1e-7)) << i;
}

TEST_F(DQNAgentTest, ANanLossRaisesWithoutStepping) {
  DQNAgent agent(small_agent(5));
  auto batch = random_batch(8, 6, 4, 3, 9);
  batch.reward[3] = std::nanf("");
  const auto online = snapshot(agent.online());
  try {
    agent.update(batch);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("loss is nan"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(same(snapshot(agent.online()), online));
  EXPECT_EQ(agent.updates(), 0);
  // The agent is still usable: the next good batch gives the same step as a fresh agent's.
  DQNAgent fresh(small_agent(5));
  auto good = random_batch(8, 6, 4, 3, 10);
  EXPECT_EQ(agent.update(good).loss, fresh.update(good).loss);
  EXPECT_TRUE(same(snapshot(agent.online()), snapshot(fresh.online())));
}

TEST_F(DQNAgentTest, GradientsAreClippedToTheConfiguredNorm) {
  DQNAgent agent(small_agent(6).grad_clip_norm(1e-3));
  auto batch = random_batch(32, 6, 4, 3, 12);
  batch.reward.mul_(100);
  auto result = agent.update(batch);
  EXPECT_GT(result.grad_norm, 1e-3);
  double norm = 0;
  for (const auto& p : agent.online()->parameters()) norm += p.grad().pow(2).sum().item<double>();
  EXPECT_NEAR(std::sqrt(norm), 1e-3, 1e-5);
}

TEST_F(DQNAgentTest, SaveLoadOfAgentAndReplayRoundTripsExactly) {
  DQNAgent a(small_agent(7).target_update_every(2));
  auto replay_options = ReplayOptions(64, 6, 4).prioritized(true);
  ReplayBuffer replay(replay_options);
  replay.add(random_batch(64, 6, 4, 3, 13));
  PolicyInput in{torch::randn({20, 6}), torch::randint(3, {20}), torch::ones({20, 4}, torch::kBool)};
  for (int k = 0; k < 5; ++k) {
    a.train_step(replay);
    a.act(in);
  }
  // One checkpoint archive holding both, as the trainer writes it.
  torch::serialize::OutputArchive out, agent_out, replay_out;
  a.save(agent_out);
  replay.save(replay_out);
  out.write("agent", agent_out);
  out.write("replay", replay_out);
  std::stringstream stream;
  out.save_to(stream);
  DQNAgent b(small_agent(99).target_update_every(2));
  ReplayBuffer replay_b(replay_options);
  torch::serialize::InputArchive archive, agent_in, replay_in;
  archive.load_from(stream);
  ASSERT_TRUE(archive.try_read("agent", agent_in));
  ASSERT_TRUE(archive.try_read("replay", replay_in));
  b.load(agent_in);
  replay_b.load(replay_in);
  EXPECT_TRUE(same(snapshot(a.online()), snapshot(b.online())));
  EXPECT_TRUE(same(snapshot(a.target()), snapshot(b.target())));
  EXPECT_EQ(a.updates(), b.updates());
  EXPECT_EQ(a.decisions(), b.decisions());
  EXPECT_DOUBLE_EQ(a.epsilon(), b.epsilon());
  // Same generator, Adam moments, counters, replay contents and priorities: both continue
  // identically.
  for (int k = 0; k < 3; ++k) {
    EXPECT_TRUE(torch::equal(a.act(in), b.act(in)));
    EXPECT_EQ(a.train_step(replay).loss, b.train_step(replay_b).loss);
  }
  EXPECT_TRUE(same(snapshot(a.online()), snapshot(b.online())));
  EXPECT_TRUE(same(snapshot(a.target()), snapshot(b.target())));
  for (int i = 0; i < 64; ++i) EXPECT_EQ(replay.priority(i), replay_b.priority(i));
}

// The fused update (docs/design.md#dqn-update) against autograd with torch::optim::Adam: the same
// losses, gradient norms, TD errors and parameters, update after update, over the variants of
// targets, weights, clipping and target updates; one batch leaves a head without rows.
TEST_F(DQNAgentTest, FusedUpdateEqualsAutogradWithTorchAdam) {
  struct Variant {
    bool double_dqn, weights;
    double clip;
    TargetUpdate target;
  };
  for (const auto& v :
       {Variant{true, false, 10.0, TargetUpdate::kHard}, Variant{false, true, 0.05, TargetUpdate::kHard},
        Variant{true, true, 0.0, TargetUpdate::kPolyak}}) {
    auto options = small_agent(21)
                       .double_dqn(v.double_dqn)
                       .grad_clip_norm(v.clip)
                       .target_update(v.target)
                       .target_update_every(4)
                       .tau(0.1);
    DQNAgent fused(options.fused_update(true)), reference(options.fused_update(false));
    ASSERT_TRUE(same(snapshot(fused.online()), snapshot(reference.online())));
    for (int k = 0; k < 10; ++k) {
      auto batch = random_batch(24, 6, 4, 3, 300 + k);
      if (k == 3) batch.head.clamp_max_(1);  // head 2 gets no rows
      auto weights = v.weights ? torch::rand({24}, generator(400 + k)) : torch::Tensor();
      const auto a = fused.update(batch, weights), b = reference.update(batch, weights);
      const std::string at = "update " + std::to_string(k + 1);
      EXPECT_NEAR(a.loss, b.loss, 1e-6 * (1 + std::abs(b.loss))) << at;
      EXPECT_NEAR(a.grad_norm, b.grad_norm, 1e-5 * (1 + b.grad_norm)) << at;
      EXPECT_NEAR(a.mean_q, b.mean_q, 1e-5) << at;
      EXPECT_TRUE(torch::allclose(a.td_errors, b.td_errors, 1e-5, 1e-5)) << at;
      const auto fo = snapshot(fused.online()), ro = snapshot(reference.online());
      const auto ft = snapshot(fused.target()), rt = snapshot(reference.target());
      for (size_t i = 0; i < fo.size(); ++i) {
        EXPECT_TRUE(torch::allclose(fo[i], ro[i], 1e-5, 1e-6)) << at << ", parameter " << i;
        EXPECT_TRUE(torch::allclose(ft[i], rt[i], 1e-5, 1e-6)) << at << ", target parameter " << i;
      }
    }
    EXPECT_FALSE(same(snapshot(fused.online()), snapshot(DQNAgent(options).online())));  // it did learn
  }
}

// A checkpoint of either update continues in the other (the Adam state is stored the same way),
// and the fused update keeps working after the network was loaded or its gradients dropped.
TEST_F(DQNAgentTest, CheckpointsMoveBetweenTheFusedAndTheAutogradUpdate) {
  DQNAgent trained(small_agent(22).target_update_every(3));
  for (int k = 0; k < 5; ++k) trained.update(random_batch(16, 6, 4, 3, 500 + k));
  torch::serialize::OutputArchive out;
  trained.save(out);
  std::stringstream stream;
  out.save_to(stream);
  auto resumed = [&](bool fused) {
    auto agent = std::make_unique<DQNAgent>(small_agent(98).target_update_every(3).fused_update(fused));
    stream.seekg(0);
    torch::serialize::InputArchive in;
    in.load_from(stream);
    agent->load(in);
    return agent;
  };
  auto fused = resumed(true), reference = resumed(false);
  for (int k = 0; k < 4; ++k) {
    auto batch = random_batch(16, 6, 4, 3, 600 + k);
    const double t = trained.update(batch).loss, f = fused->update(batch).loss, r = reference->update(batch).loss;
    EXPECT_EQ(f, t) << k;  // fused → fused: exactly
    EXPECT_NEAR(r, t, 1e-6) << k;
    if (k == 1) fused->online()->zero_grad(/*set_to_none=*/true);
  }
  EXPECT_TRUE(same(snapshot(fused->online()), snapshot(trained.online())));
  const auto f = snapshot(fused->online()), r = snapshot(reference->online());
  for (size_t i = 0; i < f.size(); ++i) EXPECT_TRUE(torch::allclose(f[i], r[i], 1e-5, 1e-6)) << i;
  EXPECT_EQ(reference->optimizer().state().size(), f.size());
}

TEST_F(DQNAgentTest, LoadRefusesACheckpointOfAnotherArchitecture) {
  DQNAgent a(small_agent());
  DQNAgent b(DQNAgentOptions(torch_modules::MultiHeadDQNOptions(7, 4, 3).trunk_hidden({16}).head_hidden({8})));
  try {
    load_saved(a, b);
    FAIL();
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("state 6, actions 4, heads 3"), std::string::npos) << what;
    EXPECT_NE(what.find("wants state 7"), std::string::npos) << what;
  }
}

// ---- a contextual bandit ----

// State: the one-hot of a context k ∈ {0..3} plus noise; robot modality m pays 1 for action
// (k + m) mod 4 and 0 otherwise; one random other action is masked; every episode is one step.
TEST_F(DQNConvergence, LearnsAMaskedContextualBanditAbove95PercentGreedyAccuracy) {
  const auto start = std::chrono::steady_clock::now();
  const int64_t S = 4, A = 4, M = 3, B = 16;
  DQNAgent agent(DQNAgentOptions(torch_modules::MultiHeadDQNOptions(S, A, M).trunk_hidden({32}).head_hidden({32}))
                     .lr(3e-3)
                     .batch_size(64)
                     .target_update_every(50)
                     .epsilon(EpsilonSchedule().start(1.0).end(0.05).steps(8000))
                     .seed(1));
  ReplayBuffer replay(ReplayOptions(4000, S, A));
  auto gen = generator(2);
  auto draw = [&](int64_t n) {
    auto k = at::randint(S, {n}, gen, torch::kLong);
    auto m = at::randint(M, {n}, gen, torch::kLong);
    auto pay = (k + m).remainder(A);
    auto blocked = (pay + at::randint(1, A, {n}, gen, torch::kLong)).remainder(A);
    auto mask = torch::ones({n, A}, torch::kBool).scatter_(1, blocked.unsqueeze(1), false);
    auto state = torch::one_hot(k, S).to(torch::kFloat) + 0.1 * at::randn({n, S}, gen);
    return std::make_tuple(PolicyInput{state, m, mask}, pay);
  };
  for (int it = 0; it < 1500; ++it) {
    auto [in, pay] = draw(B);
    auto a = agent.act(in);
    ASSERT_TRUE(in.mask.gather(1, a.unsqueeze(1)).all().item<bool>());
    add_one_step(replay, in, a, (a == pay).to(torch::kFloat));
    if (replay.size() >= 256) agent.train_step(replay);
  }
  auto [test, pay] = draw(3000);
  const double accuracy = (agent.greedy(test) == pay).to(torch::kDouble).mean().item<double>();
  EXPECT_GT(accuracy, 0.95);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_LT(seconds, 30.0);
  std::cout << "bandit: greedy accuracy " << accuracy << " after " << agent.updates() << " updates in " << seconds
            << " s\n";
}

TEST_F(DQNAgentTest, LoadRefusesACheckpointOfTheOtherArchitectureOfTheSameSizes) {
  auto equivariant = [] {
    return DQNAgentOptions(torch_modules::MultiHeadDQNOptions(6, 4, 3)
                               .trunk_hidden({16})
                               .head_hidden({8})
                               .architecture(torch_modules::DQNArchitecture::kEquivariant)
                               .candidate_blocks({1, 1}));
  };
  for (bool from_equivariant : {false, true}) {
    DQNAgent a(from_equivariant ? equivariant() : small_agent());
    DQNAgent b(from_equivariant ? small_agent() : equivariant());
    try {
      load_saved(a, b);
      FAIL() << from_equivariant;
    } catch (const Error& e) {
      const std::string what = e.what();
      EXPECT_NE(
          what.find(from_equivariant ? "network is 'equivariant' (candidate blocks [1, 1])" : "network is 'concat'"),
          std::string::npos)
          << what;
    }
  }
  // The same architecture loads, and the equivariant agent updates (by autograd: the options ask
  // for the fused update, whose passes refuse this network) from the loaded state.
  DQNAgent a(equivariant().seed(4)), b(equivariant().seed(5));
  ASSERT_TRUE(a.options().fused_update());
  load_saved(a, b);
  EXPECT_TRUE(same(snapshot(a.online()), snapshot(b.online())));
  const auto loaded = snapshot(b.online());
  EXPECT_NO_THROW(b.update(random_batch(32, 6, 4, 3, 7)));
  EXPECT_FALSE(same(snapshot(b.online()), loaded));
}

// A set bandit: 4 candidate slots of (value v_i, distance d_i) and NOP; action i pays v_i − d_i,
// NOP pays 0. The equivariant network has to learn one comparison, shared by the slots.
namespace {

// The agent of the set bandits below: I = 4 slots of (v_i, d_i), two heads.
DQNAgentOptions set_bandit_agent(bool reward_head) {
  return DQNAgentOptions(torch_modules::MultiHeadDQNOptions(8, 5, 2)
                             .trunk_hidden({32, 32})
                             .head_hidden({32})
                             .architecture(torch_modules::DQNArchitecture::kEquivariant)
                             .candidate_blocks({1, 1})
                             .reward_head(reward_head))
      .lr(3e-3)
      .batch_size(64)
      .target_update_every(50)
      .epsilon(EpsilonSchedule().start(1.0).end(0.05).steps(8000))
      .seed(1);
}

}  // namespace

TEST_F(DQNConvergence, TheEquivariantNetworkLearnsToPickTheBestCandidateOfASet) {
  const int64_t I = 4, S = 2 * I, A = I + 1, M = 2, B = 16;
  DQNAgent agent(set_bandit_agent(false));
  ReplayBuffer replay(ReplayOptions(4000, S, A));
  auto gen = generator(3);
  auto draw = [&](int64_t n) {
    auto v = at::rand({n, I}, gen), d = 0.5 * at::rand({n, I}, gen);
    auto pay = torch::cat({v - d, torch::zeros({n, 1})}, 1);
    auto state = torch::cat({v, d}, 1);  // blocks (v_1..v_I), (d_1..d_I)
    auto m = at::randint(M, {n}, gen, torch::kLong);
    return std::make_tuple(PolicyInput{state, m, torch::ones({n, A}, torch::kBool)}, pay);
  };
  for (int it = 0; it < 1000; ++it) {
    auto [in, pay] = draw(B);
    auto a = agent.act(in);
    add_one_step(replay, in, a, pay.gather(1, a.unsqueeze(1)).squeeze(1));
    if (replay.size() >= 256) agent.train_step(replay);
  }
  auto [test, pay] = draw(3000);
  auto chosen = pay.gather(1, agent.greedy(test).unsqueeze(1)).squeeze(1);
  const double regret = (std::get<0>(pay.max(1)) - chosen).mean().item<double>();
  const double best = (agent.greedy(test) == pay.argmax(1)).to(torch::kDouble).mean().item<double>();
  const double random_regret = (std::get<0>(pay.max(1)) - pay.mean(1)).mean().item<double>();
  EXPECT_LT(regret, 0.05 * random_regret);
  EXPECT_GT(best, 0.9);
  std::cout << "set bandit: best slot " << best << ", regret " << regret << " (a random action's " << random_regret
            << ") after " << agent.updates() << " updates\n";
}

// ---- the reward head (docs/design.md#reward-head) ----

namespace {

DQNAgentOptions reward_head_agent(double weight, uint64_t seed = 0) {
  return DQNAgentOptions(torch_modules::MultiHeadDQNOptions(8, 5, 2)
                             .trunk_hidden({16})
                             .head_hidden({})
                             .architecture(torch_modules::DQNArchitecture::kEquivariant)
                             .candidate_blocks({1, 1})
                             .reward_head(true))
      .reward_head_weight(weight)
      .seed(seed);
}

// random_batch with every action's expected reward, slot 2 masked in half the rows.
Transitions with_candidate_rewards(Transitions b, uint64_t seed) {
  auto gen = generator(seed);
  const int64_t B = b.size(), A = b.next_mask.size(1);
  b.candidate_reward = at::randn({B, A}, gen);
  b.candidate_valid = torch::ones({B, A}, torch::kBool);
  b.candidate_valid.narrow(0, 0, B / 2).select(1, 2).fill_(false);
  return b;
}

}  // namespace

// The loss by hand: Huber(R̂.detach + Ĉ − y) on the taken action plus w · the mean over each row's
// valid actions of Huber(R̂ − r̄); the TD term leaves R̂'s own output row alone.
TEST_F(DQNAgentTest, TheRewardHeadsLossByHandAndTdDoesNotMoveRHat) {
  auto batch = with_candidate_rewards(random_batch(32, 8, 5, 2, 21), 22);
  batch.action = torch::where(batch.candidate_valid.gather(1, batch.action.unsqueeze(1)).squeeze(1), batch.action,
                              torch::full_like(batch.action, 4));
  for (double w : {0.0, 0.5}) {
    DQNAgent agent(reward_head_agent(w, 3));
    auto last = agent.online()->head(0)->ptr(0)->as<torch::nn::Linear>();  // 3H → (R̂, Ĉ)
    torch::Tensor parts, y;
    {
      torch::NoGradGuard no_grad;
      parts = agent.online()->forward_parts(batch.state, batch.head);
      y = agent.targets(batch);
    }
    auto q = parts.sum(2).gather(1, batch.action.unsqueeze(1)).squeeze(1);
    const double td = torch::huber_loss(q, y).item<double>();
    double reward_loss = 0;
    for (int64_t b = 0; b < 32; ++b) {
      double sum = 0, n = 0;
      for (int64_t a = 0; a < 5; ++a) {
        if (!batch.candidate_valid[b][a].item<bool>()) continue;
        const double d = std::fabs(parts[b][a][0].item<double>() - batch.candidate_reward[b][a].item<double>());
        sum += d <= 1 ? 0.5 * d * d : d - 0.5;
        n += 1;
      }
      reward_loss += sum / n / 32;
    }
    const auto r_row = last->weight[0].clone(), c_row = last->weight[1].clone();
    const auto r_bias = last->bias[0].clone();
    const auto up = agent.update(batch);
    EXPECT_NEAR(up.reward_loss, reward_loss, 1e-5);
    EXPECT_NEAR(up.loss, td + w * reward_loss, 1e-5);
    EXPECT_FALSE(torch::equal(c_row, last->weight[1]));
    if (w == 0) {
      EXPECT_TRUE(torch::equal(r_row, last->weight[0]));  // no gradient reached R̂'s row
      EXPECT_TRUE(torch::equal(r_bias, last->bias[0]));
    } else {
      EXPECT_FALSE(torch::equal(r_row, last->weight[0]));
    }
  }
  // A batch without the candidates' rewards is refused, naming them.
  DQNAgent agent(reward_head_agent(1.0));
  try {
    agent.update(random_batch(8, 8, 5, 2, 23));
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("candidate_reward"), std::string::npos) << e.what();
  }
  EXPECT_THROW(DQNAgent(reward_head_agent(-1.0)), Error);
}

// The set bandit of the equivariant test, learnt with the reward head from every candidate's
// reward: the greedy policy picks the best slot and R̂ is the reward of every valid action.
TEST_F(DQNConvergence, TheRewardHeadLearnsEveryCandidatesReward) {
  const int64_t I = 4, S = 2 * I, A = I + 1, M = 2, B = 16;
  DQNAgent agent(set_bandit_agent(true));
  ReplayBuffer replay(ReplayOptions(4000, S, A).candidate_rewards(true));
  auto gen = generator(3);
  auto draw = [&](int64_t n) {
    auto v = at::rand({n, I}, gen), d = 0.5 * at::rand({n, I}, gen);
    auto pay = torch::cat({v - d, torch::zeros({n, 1})}, 1);
    auto m = at::randint(M, {n}, gen, torch::kLong);
    return std::make_tuple(PolicyInput{torch::cat({v, d}, 1), m, torch::ones({n, A}, torch::kBool)}, pay);
  };
  for (int it = 0; it < 1000; ++it) {
    auto [in, pay] = draw(B);
    auto a = agent.act(in);
    Transitions t{in.state,
                  in.head,
                  a,
                  pay.gather(1, a.unsqueeze(1)).squeeze(1),
                  torch::zeros_like(in.state),
                  torch::ones_like(in.mask),
                  torch::ones({B}),
                  torch::Tensor(),
                  pay,
                  in.mask};
    replay.add(t);
    if (replay.size() >= 256) agent.train_step(replay);
  }
  auto [test, pay] = draw(3000);
  torch::NoGradGuard no_grad;
  const auto r_hat = agent.online()->forward_parts(test.state, test.head).select(2, 0);
  const double r_error = (r_hat - pay).abs().mean().item<double>();
  const double best = (agent.greedy(test) == pay.argmax(1)).to(torch::kDouble).mean().item<double>();
  EXPECT_LT(r_error, 0.05 * pay.abs().mean().item<double>());
  EXPECT_GT(best, 0.9);
  std::cout << "set bandit with the reward head: best slot " << best << ", mean |R^ - r| " << r_error << "\n";
}
