// Tests of trainers/rl/src/learner.cpp, the Learner of docs/design.md#dqn: what a joint step
// stores in the replay (one transition per deciding row, the configured reward, n-step returns,
// slot-permuted copies), when it learns, that an update is the agent's own on that replay, the
// target copy, ε's clock, what the gradient hook sees, and a failed update named with its round.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "envs/perceived/perceived_env_util.h"
#include "m2as/agents/curiosity.h"
#include "m2as/agents/dqn_agent.h"
#include "m2as/agents/joint_transitions.h"
#include "m2as/agents/replay.h"
#include "m2as/core/error.h"
#include "m2as/trainers/evaluation/rollout.h"
#include "m2as/trainers/rl/learner.h"
#include "m2as/trainers/rl/rl_config.h"
#include "m2as/trainers/run/config.h"
#include "test_util.h"
#include "trainers/train_util.h"

using namespace m2as;
using namespace m2as::trainers;
using m2as::testing::error_of;

namespace {

// A learner on two small worlds with an untrained M²VAE, and what it stores into and learns with.
struct Setting {
  RLConfig cfg;
  envs::PerceivedEnv env;
  agents::DQNAgent agent;
  agents::ReplayBuffer replay;
  ProcessGroup group;
  std::unique_ptr<agents::Curiosity> curiosity;
  Learner learner;

  explicit Setting(const std::vector<std::string>& sets, int worlds = 2, bool with_curiosity = false)
      : cfg(config(sets)),
        env(cfg.env, m2as::testing::env_vae(), worlds),
        agent(cfg.agent_options(env.vae())),
        replay(cfg.replay_options(env)),
        curiosity(with_curiosity ? std::make_unique<agents::Curiosity>(cfg.curiosity_options(env.vae())) : nullptr),
        learner(cfg, agent, replay, env.num_envs() * env.num_robots(), group, "no/checkpoint.pt", curiosity.get()) {
    if (cfg.env.reward_measure() == envs::RewardMeasure::kClassKl) env.set_class_belief(belief(cfg));
    std::vector<uint64_t> seeds;
    for (int e = 0; e < worlds; ++e) seeds.push_back(11 + e);
    env.reset_all(seeds);
    learner.start_round(0);
  }

  // A class belief for the world's classes on the latent space: per modality, class means drawn from a fixed seed,
  // unit variances, a uniform prior.
  static envs::ClassBelief belief(const RLConfig& cfg) {
    const int64_t C = cfg.env.world().classes().size();
    torch::manual_seed(7);
    std::vector<torch_modules::GaussianNaiveBayes> by(3);
    const auto prior = torch::full({C}, -std::log(static_cast<double>(C)), torch::kDouble);
    for (auto& nb : by) nb.set_state(torch::randn({C, 2}), torch::ones({C, 2}), prior.to(torch::kFloat));
    return envs::ClassBelief(std::move(by), prior);
  }

  // The small config of the training tests with `sets` applied as --set overrides.
  static RLConfig config(const std::vector<std::string>& sets) {
    auto c = m2as::testing::small_rl();
    for (const auto& s : sets) c.apply_override(s);
    return read_rl_config(c);
  }

  // One joint step in which every deciding robot takes its first candidate, handed to the learner
  // as the rollout would (after `edit` changed its result); the step as the learner saw it.
  RolloutStep step(int64_t index, const std::function<void(envs::StepResult&)>& edit = {}) {
    const auto& b = env.batch();
    RolloutStep s;
    s.step = index;
    s.rows = b.active.nonzero().flatten();
    s.decision.input = {b.state.index_select(0, s.rows), b.head.index_select(0, s.rows),
                        b.mask.index_select(0, s.rows)};
    s.actions = torch::zeros({s.rows.numel()}, torch::kLong);
    auto all = torch::full({env.num_envs() * env.num_robots()}, env.num_candidates(), torch::kLong);
    all.index_put_({s.rows}, s.actions);
    s.result = env.step(all);
    if (edit) edit(s.result);
    learner.on_step(env, s);
    return s;
  }
};

}  // namespace

TEST(Learner, StoresOneTransitionPerDecidingRowWithTheRobotsOwnReward) {
  Setting s({"train.learning_starts=100000", "env.team_reward=individual"});
  const auto step = s.step(1);
  const int64_t n = step.rows.numel();
  ASSERT_EQ(n, 6);  // 2 worlds × 3 robots, all deciding at the start
  EXPECT_EQ(s.replay.size(), n);
  EXPECT_EQ(s.learner.transitions(), n);
  const auto stored = s.replay.get(torch::arange(n));
  EXPECT_TRUE(torch::equal(stored.state, step.decision.input.state));
  EXPECT_TRUE(torch::equal(stored.action, step.actions));
  EXPECT_TRUE(torch::equal(stored.reward, step.result.robot_reward.index_select(0, step.rows)));
  EXPECT_TRUE(torch::equal(stored.next_state, s.env.batch().state.index_select(0, step.rows)));
  const auto done = step.result.robot_done.index_select(0, step.rows);
  EXPECT_TRUE(torch::equal(stored.done, done.to(torch::kFloat)));
  // A robot that is done has no valid next action.
  EXPECT_TRUE(
      torch::equal(stored.next_mask, s.env.batch().mask.index_select(0, step.rows) & done.logical_not().unsqueeze(1)));
  EXPECT_EQ(s.agent.updates(), 0);  // far below learning_starts
}

TEST(Learner, WithATeamRewardEveryRobotOfAWorldLearnsTheWorldsReward) {
  Setting s({"train.learning_starts=100000", "env.team_reward=mean"});
  const auto step = s.step(1);
  const auto stored = s.replay.get(torch::arange(step.rows.numel()));
  const int K = s.env.num_robots();
  for (int64_t j = 0; j < step.rows.numel(); ++j) {
    const int64_t world = step.rows[j].item<int64_t>() / K;
    EXPECT_EQ(stored.reward[j].item<float>(), step.result.team_reward[world].item<float>()) << j;
  }
}

TEST(Learner, LearnsOnlyOnceTheReplayHoldsLearningStartsAndABatch) {
  // 6 rows a step; learning_starts 10 and a batch of 8: the first step (6 stored) does not
  // learn, the second (12) makes updates_per_step updates, and so does every step after.
  Setting s({"train.learning_starts=10", "train.updates_per_step=3", "agent.batch_size=8"});
  s.step(1);
  EXPECT_EQ(s.agent.updates(), 0);
  EXPECT_EQ(s.learner.round_sums().updates, 0);
  s.step(2);
  ASSERT_GE(s.replay.size(), 10);
  EXPECT_EQ(s.agent.updates(), 3);
  s.step(3);
  EXPECT_EQ(s.agent.updates(), 6);
  EXPECT_EQ(s.learner.round_sums().updates, 6);
  EXPECT_EQ(s.learner.round_sums().steps, 3);
  // A new round's sums start at zero; the transitions count on.
  const int64_t stored = s.learner.transitions();
  s.learner.start_round(1);
  EXPECT_EQ(s.learner.round_sums().updates, 0);
  EXPECT_EQ(s.learner.round_sums().loss, 0.0);
  EXPECT_EQ(s.learner.transitions(), stored);
  // finish_round of a single process makes no update of its own.
  s.learner.finish_round();
  EXPECT_EQ(s.agent.updates(), 6);
}

TEST(Learner, AnUpdateIsTheAgentsOwnTrainStepOnTheSameReplay) {
  const std::vector<std::string> sets{"train.learning_starts=8", "agent.batch_size=8"};
  Setting a(sets), b(sets);
  a.step(1);
  b.step(1);
  a.step(2);  // 12 stored: one update through the learner
  ASSERT_EQ(a.agent.updates(), 1);
  // The same transitions into b's replay by hand, and b's agent's own update on it.
  b.replay.add(a.replay.get(torch::arange(a.replay.size()).slice(0, b.replay.size())));
  ASSERT_EQ(b.replay.size(), a.replay.size());
  const auto update = b.agent.train_step(b.replay);
  EXPECT_EQ(a.learner.round_sums().loss, update.loss);
  EXPECT_EQ(a.learner.round_sums().mean_q, update.mean_q);
  EXPECT_EQ(a.learner.round_sums().mean_abs_td, update.mean_abs_td);
  EXPECT_EQ(a.learner.round_sums().grad_norm, update.grad_norm);
  const auto pa = a.agent.online()->parameters(), pb = b.agent.online()->parameters();
  for (size_t i = 0; i < pa.size(); ++i) EXPECT_TRUE(torch::equal(pa[i], pb[i])) << i;
}

TEST(Learner, NStepReturnsAreStoredAfterTheirStepsAndSlotCopiesAreStoredButNotCounted) {
  // A row's oldest step leaves its accumulator as a 3-step transition once three are pending, and
  // every pending one leaves when the robot is done.
  Setting n_step({"train.learning_starts=100000", "replay.n_step=3"});
  int64_t expected = 0;
  std::map<int64_t, int> pending;  // row -> steps held
  for (int64_t k = 1; k <= 4; ++k) {
    const auto step = n_step.step(k);
    for (int64_t j = 0; j < step.rows.numel(); ++j) {
      const int64_t row = step.rows[j].item<int64_t>();
      ++pending[row];
      if (step.result.robot_done[row].item<bool>())
        expected += pending[row], pending[row] = 0;
      else if (pending[row] == 3)
        ++expected, --pending[row];
    }
    EXPECT_EQ(n_step.replay.size(), expected) << "after step " << k;
  }
  EXPECT_GT(expected, 0);
  EXPECT_EQ(n_step.learner.transitions(), n_step.replay.size());

  Setting copies({"train.learning_starts=100000", "train.slot_permutations=2"});
  const auto step = copies.step(1);
  EXPECT_EQ(copies.replay.size(), 3 * step.rows.numel());  // the step and two reordered copies
  EXPECT_EQ(copies.learner.transitions(), step.rows.numel());
}

TEST(Learner, TheTargetNetworkIsTheOnlineOneEveryTargetUpdateEveryUpdates) {
  Setting s(
      {"train.learning_starts=6", "agent.batch_size=6", "agent.target_update=hard", "agent.target_update_every=2"});
  const auto same = [&] {
    const auto online = s.agent.online()->parameters(), target = s.agent.target()->parameters();
    for (size_t i = 0; i < online.size(); ++i)
      if (!torch::equal(online[i], target[i])) return false;
    return true;
  };
  s.step(1);  // update 1
  ASSERT_EQ(s.agent.updates(), 1);
  EXPECT_FALSE(same());
  s.step(2);  // update 2: copied
  ASSERT_EQ(s.agent.updates(), 2);
  EXPECT_TRUE(same());
}

TEST(Learner, EpsilonFollowsTheDecisionsOfTheExploringPolicy) {
  Setting s({"train.learning_starts=100000", "agent.epsilon.start=1.0", "agent.epsilon.end=0.2",
             "agent.epsilon.steps=100", "agent.epsilon.decay=linear"});
  agents::ExploringPolicy exploring(s.agent);
  std::vector<uint64_t> seeds{21, 22};
  play(s.env, exploring, seeds, 2, {&s.learner});
  const int64_t decisions = s.agent.decisions();
  ASSERT_GT(decisions, 0);
  EXPECT_EQ(decisions, s.learner.transitions());  // one decision, one stored transition
  EXPECT_DOUBLE_EQ(s.agent.epsilon(), decisions >= 100 ? 0.2 : 1.0 - 0.8 * static_cast<double>(decisions) / 100);
}

TEST(Learner, TheGradientHookSeesEveryParametersGradientOnceAnUpdate) {
  // What a distributed run averages over the ranks: every gradient element of the online
  // network (the fused update hands them over as one flat tensor), once per update.
  for (const char* fused : {"true", "false"}) {
    Setting s({"train.learning_starts=6", "train.updates_per_step=2", "agent.batch_size=6",
               std::string("agent.fused_update=") + fused});
    int calls = 0;
    int64_t elements = 0;
    double norm = 0;
    s.agent.set_gradient_hook([&](const std::vector<torch::Tensor>& grads) {
      ++calls;
      elements = 0;
      for (const auto& g : grads) elements += g.numel(), norm += g.norm().item<double>();
    });
    s.step(1);
    int64_t parameters = 0;
    for (const auto& p : s.agent.online()->parameters()) parameters += p.numel();
    EXPECT_EQ(calls, 2) << fused;
    EXPECT_EQ(elements, parameters) << fused;
    EXPECT_GT(norm, 0.0) << fused;
  }
}

TEST(Learner, AFailedUpdateNamesItsRoundAndTheCheckpointKept) {
  Setting s({"train.learning_starts=6", "agent.batch_size=6", "env.team_reward=individual"});
  s.learner.start_round(4);
  const auto msg = error_of(
      [&] { s.step(1, [](envs::StepResult& r) { r.robot_reward.fill_(std::numeric_limits<float>::quiet_NaN()); }); });
  EXPECT_NE(msg.find("train: round 5: DQN update 1: the loss is nan"), std::string::npos) << msg;
  EXPECT_NE(msg.find("the last good checkpoint (none yet) is kept"), std::string::npos) << msg;
}

namespace {

// Takes the first candidate a teammate claimed (the claims block of decide_in_turn), else the first valid one.
class Follower : public agents::Policy {
 public:
  Follower(const envs::StateLayout::Block& claims, int candidates) : claims_(claims), candidates_(candidates) {}
  torch::Tensor act(const agents::Decision& d) override {
    const auto& s = d.input.state;
    const auto& mask = d.input.mask;
    auto out = torch::empty({s.size(0)}, torch::kLong);
    for (int64_t r = 0; r < s.size(0); ++r) {
      int64_t pick = -1;
      for (int i = 0; i < candidates_ && pick < 0; ++i)
        if (mask[r][i].item<bool>() &&
            s[r].narrow(0, claims_.start + i * claims_.width, claims_.width).sum().item<float>() > 0)
          pick = i;
      for (int i = 0; i <= candidates_ && pick < 0; ++i)
        if (mask[r][i].item<bool>()) pick = i;
      out[r] = pick;
    }
    return out;
  }
  std::string name() const override { return "follower"; }

 private:
  envs::StateLayout::Block claims_;
  int candidates_;
};

}  // namespace

// decide_in_turn (docs/design.md#in-turn): a stored transition's next state is the state its robot decided on at its
// next decision, with the claims of that step, not the batch's state after the step.
TEST(Learner, InTurnTransitionsEndInTheStatesTheRobotsDecidedOnNext) {
  Setting s({"train.learning_starts=100000", "env.decide_in_turn=true"});
  const auto* claims = s.env.layout().block(envs::StateLayout::Field::kClaims);
  ASSERT_NE(claims, nullptr);
  Follower follower(*claims, s.env.num_candidates());
  int64_t decisions = 0;
  struct Count : RolloutObserver {
    int64_t* n;
    explicit Count(int64_t* n) : n(n) {}
    void on_step(const envs::PerceivedEnv&, const RolloutStep& st) override { *n += st.rows.numel(); }
  } count(&decisions);
  play(s.env, follower, {11, 12}, 2, {&s.learner, &count});
  ASSERT_EQ(s.replay.size(), decisions);  // every decision stored once, the waiting ones too
  const auto stored = s.replay.get(torch::arange(s.replay.size()));
  const auto claim_columns = stored.state.narrow(1, claims->start, s.env.num_candidates() * claims->width);
  EXPECT_GT(claim_columns.sum().item<float>(), 0.f) << "no robot saw a claim: the test would prove nothing";
  // Every next state of a robot that went on is one of the states decided on (its own next one).
  const auto going_on = (stored.done == 0).nonzero().flatten();
  ASSERT_GT(going_on.numel(), 0);
  const auto next = stored.next_state.index_select(0, going_on);
  const auto found = (next.unsqueeze(1) == stored.state.unsqueeze(0)).all(2).any(1);
  EXPECT_TRUE(found.all().item<bool>()) << found;
  const auto next_claims = next.narrow(1, claims->start, s.env.num_candidates() * claims->width);
  EXPECT_GT(next_claims.sum().item<float>(), 0.f);  // and some of them hold claims
}

// agent.vdn (docs/design.md#vdn): one team row per world and step, the robots' transitions side by side, with the
// world's team reward.
TEST(Learner, WithVdnEachWorldsStepIsOneTeamRowWithTheTeamReward) {
  EXPECT_NE(error_of([] {
              Setting::config({"agent.vdn=true", "env.team_reward=individual"});
            }).find("key 'agent.vdn': needs env.team_reward: sum or mean"),
            std::string::npos);
  Setting s({"train.learning_starts=100000", "env.team_reward=sum", "agent.vdn=true"});
  const int K = s.env.num_robots();
  const int64_t S = s.env.state_dim(), A = s.env.num_actions();
  const auto step = s.step(1);
  ASSERT_EQ(step.rows.numel(), 2 * K);
  ASSERT_EQ(s.replay.size(), 2);
  const auto stored = s.replay.get(torch::arange(2));
  ASSERT_EQ(stored.state.size(1), K * S);
  for (int w = 0; w < 2; ++w) {
    EXPECT_EQ(stored.reward[w].item<float>(), step.result.team_reward[w].item<float>());
    EXPECT_NEAR(step.result.team_reward[w].item<float>(),
                step.result.robot_reward.narrow(0, w * K, K).sum().item<float>(), 1e-6);
    const auto heads =
        agents::decode_team(stored.head.narrow(0, w, 1), K, s.agent.options().network().num_heads() + 1)[0];
    const auto actions = agents::decode_team(stored.action.narrow(0, w, 1), K, A + 1)[0];
    for (int k = 0; k < K; ++k) {
      EXPECT_TRUE(torch::equal(stored.state[w].narrow(0, k * S, S), step.decision.input.state[w * K + k]));
      EXPECT_TRUE(torch::equal(stored.next_state[w].narrow(0, k * S, S), s.env.batch().state[w * K + k]));
      EXPECT_EQ(heads[k].item<int64_t>(), s.env.batch().head[w * K + k].item<int64_t>());
      EXPECT_EQ(actions[k].item<int64_t>(), 0);
    }
  }
}

// agent.vdn with decide_in_turn: a world's team row waits for its next step, and each robot that goes on ends in the
// state it decided on then; every decision is in exactly one team row.
TEST(Learner, WithVdnInTurnTeamRowsEndInTheStatesTheRobotsDecidedOnNext) {
  Setting s({"train.learning_starts=100000", "env.decide_in_turn=true", "env.team_reward=sum", "agent.vdn=true"});
  const auto* claims = s.env.layout().block(envs::StateLayout::Field::kClaims);
  ASSERT_NE(claims, nullptr);
  Follower follower(*claims, s.env.num_candidates());
  const int K = s.env.num_robots();
  struct Record : RolloutObserver {
    int K;
    int64_t world_steps = 0, decisions = 0;
    std::vector<torch::Tensor> states;
    explicit Record(int K) : K(K) {}
    void on_step(const envs::PerceivedEnv&, const RolloutStep& st) override {
      world_steps += std::get<0>(torch::_unique(torch::div(st.rows, K, "floor"))).numel();
      decisions += st.rows.numel();
      states.push_back(st.decision.input.state);
    }
  } record(K);
  play(s.env, follower, {11, 12}, 2, {&s.learner, &record});
  ASSERT_EQ(s.replay.size(), record.world_steps);
  // Only each world's last team row is terminal (one episode per world): a row that waited is not.
  EXPECT_EQ((s.replay.get(torch::arange(s.replay.size())).done == 1).sum().item<int64_t>(), 2);
  const int64_t S = s.env.state_dim(), A = s.env.num_actions();
  const auto stored = s.replay.get(torch::arange(s.replay.size()));
  const auto decided = torch::cat(record.states);
  const auto heads = agents::decode_team(stored.head, K, s.agent.options().network().num_heads() + 1);
  EXPECT_EQ((heads >= 0).sum().item<int64_t>(), record.decisions);
  int64_t checked = 0;
  for (int64_t j = 0; j < stored.size(); ++j)
    for (int k = 0; k < K; ++k) {
      if (!stored.next_mask[j].narrow(0, k * A, A).any().item<bool>()) continue;
      const auto next = stored.next_state[j].narrow(0, k * S, S);
      EXPECT_TRUE((decided == next.unsqueeze(0)).all(1).any().item<bool>()) << j << " " << k;
      ++checked;
    }
  EXPECT_GT(checked, 0);
}

// curiosity.information false: the robots learn from their travel cost alone; every row carries its 1-step window
// of policy states, and n-step rows the window of their steps (docs/design.md#curiosity).
TEST(Learner, WithCuriosityRowsCarryTheirWindowAndTheRewardIsTheTravelAlone) {
  Setting s({"train.learning_starts=100000", "env.team_reward=individual", "env.travel_cost=0.5", "curiosity.icm=true",
             "curiosity.information=false"},
            2, /*curiosity=*/true);
  const auto step = s.step(1);
  const int64_t n = step.rows.numel();
  ASSERT_EQ(s.replay.size(), n);
  const auto stored = s.replay.get(torch::arange(n));
  EXPECT_TRUE(torch::equal(stored.reward, -step.result.travel_cost.index_select(0, step.rows)));
  EXPECT_TRUE((stored.reward <= 0).all().item<bool>());  // a drive costs, and nothing else is paid
  EXPECT_TRUE((stored.reward < 0).any().item<bool>());
  EXPECT_TRUE(torch::equal(stored.curiosity_obs.select(1, 0), step.decision.input.state));
  EXPECT_TRUE(torch::equal(stored.curiosity_obs.select(1, 1), stored.next_state));
  EXPECT_TRUE(torch::equal(stored.curiosity_action.select(1, 0), step.actions));
  EXPECT_TRUE(torch::equal(stored.curiosity_mask.select(1, 0), step.decision.input.mask));
  // The travel cost is λ_d times the normalised distance: the information part is gone from the reward.
  const auto info =
      step.result.robot_reward.index_select(0, step.rows) + step.result.travel_cost.index_select(0, step.rows);
  EXPECT_TRUE(torch::allclose(info, step.result.kl.index_select(0, step.rows), 1e-5, 1e-6));
}

// curiosity.input readings: o_t is the robot's last reading (zeros at the start), o_{t+1} the one it just took.
TEST(Learner, ReadingWindowsHoldTheLastAndTheNewReading) {
  Setting s(
      {"train.learning_starts=100000", "env.team_reward=individual", "curiosity.icm=true", "curiosity.input=readings"},
      2, /*curiosity=*/true);
  const auto first = s.step(1);
  const int64_t n = first.rows.numel();
  const auto a = s.replay.get(torch::arange(n));
  ASSERT_EQ(a.curiosity_obs.size(2), s.env.reading_width());
  EXPECT_TRUE(torch::equal(a.curiosity_obs.select(1, 0), torch::zeros({n, s.env.reading_width()})));
  EXPECT_TRUE(torch::equal(a.curiosity_obs.select(1, 1), first.result.readings.index_select(0, first.rows)));
  EXPECT_GT(a.curiosity_obs.select(1, 1).abs().sum().item<double>(), 0);
  const auto second = s.step(2);
  const auto b = s.replay.get(torch::arange(n, n + second.rows.numel()));
  // Each robot's o_t now is what it read in the first step.
  auto position = torch::full({s.env.num_envs() * s.env.num_robots()}, -1, torch::kLong);
  position.index_put_({first.rows}, torch::arange(n));
  EXPECT_TRUE(torch::equal(b.curiosity_obs.select(1, 0),
                           a.curiosity_obs.select(1, 1).index_select(0, position.index_select(0, second.rows))));
}

// curiosity.end_reward: a robot that stops before its world's episode is over waits; its last transition is stored
// when the world ends, with end_reward per PoI the team's class belief classifies correctly then.
TEST(Learner, TheEndRewardIsPaidOnEachRobotsLastTransitionWhenItsWorldEnds) {
  Setting s({"train.learning_starts=100000", "env.team_reward=individual", "env.reward_measure=class_kl",
             "curiosity.end_reward=0.25"},
            1);
  const int K = s.env.num_robots();
  // Step 1: robot 0 stops (NOP), the others observe their first candidate.
  const auto& b = s.env.batch();
  RolloutStep st;
  st.step = 1;
  st.rows = b.active.nonzero().flatten();
  st.decision.input = {b.state.index_select(0, st.rows), b.head.index_select(0, st.rows),
                       b.mask.index_select(0, st.rows)};
  st.actions = torch::zeros({K}, torch::kLong);
  st.actions[0] = s.env.num_candidates();
  st.result = s.env.step(st.actions);
  s.learner.on_step(s.env, st);
  EXPECT_EQ(s.replay.size(), K - 1);  // robot 0's terminal row waits
  // Then every robot stops: the world is over, every held and final row is stored with its end reward.
  const auto& b2 = s.env.batch();
  RolloutStep last;
  last.step = 2;
  last.rows = b2.active.nonzero().flatten();
  ASSERT_EQ(last.rows.numel(), K - 1);
  last.decision.input = {b2.state.index_select(0, last.rows), b2.head.index_select(0, last.rows),
                         b2.mask.index_select(0, last.rows)};
  last.actions = torch::full({K - 1}, s.env.num_candidates(), torch::kLong);
  auto all = torch::full({K}, s.env.num_candidates(), torch::kLong);
  last.result = s.env.step(all);
  ASSERT_TRUE(last.result.done[0].item<bool>());
  s.learner.on_step(s.env, last);
  ASSERT_EQ(s.replay.size(), 2 * K - 1);
  int64_t right = 0;
  const auto guess = s.env.class_log_belief(0).argmax(1);
  for (size_t o = 0; o < s.env.world(0).objects.size(); ++o)
    right += guess[static_cast<int64_t>(o)].item<int64_t>() == s.env.world(0).objects[o].class_id;
  const auto stored = s.replay.get(torch::arange(2 * K - 1));
  ASSERT_GT(right, 0);  // so that a missing end reward shows
  int paid = 0;
  for (int64_t j = 0; j < 2 * K - 1; ++j) {
    if (stored.done[j].item<float>() < 0.5) {  // an observation of step 1 that goes on: its own reward, no end reward
      int64_t r = 0;
      while (r < K && !torch::equal(st.decision.input.state[r], stored.state[j])) ++r;
      ASSERT_LT(r, K) << j;
      EXPECT_EQ(stored.reward[j].item<float>(), st.result.robot_reward[r].item<float>()) << j;
      continue;
    }
    ++paid;
    // Terminal rows: the NOPs (reward 0) plus the end reward.
    EXPECT_FLOAT_EQ(stored.reward[j].item<float>(), static_cast<float>(0.25 * right)) << j;
  }
  EXPECT_EQ(paid, K);  // every robot's last transition, robot 0's included
}

// Deciding in turn with 3-step returns, the recommended team's learner: each row's window holds the states its robot
// decided on, claims included, and its last observation is the row's next state.
TEST(Learner, InTurnNStepWindowsChainTheDecidedStates) {
  Setting s({"train.learning_starts=100000", "env.team_reward=individual", "env.decide_in_turn=true", "replay.n_step=3",
             "curiosity.icm=true"},
            2, /*curiosity=*/true);
  std::vector<RolloutStep> steps;
  for (int64_t i = 1; i <= 12 && s.env.batch().active.any().item<bool>(); ++i) {
    const auto& b = s.env.batch();
    RolloutStep st;
    st.step = i;
    st.rows = b.active.nonzero().flatten();
    // The claimed states the rollout would hand the policy: every robot takes its first candidate.
    st.actions = torch::zeros({st.rows.numel()}, torch::kLong);
    auto joint = torch::full({s.env.num_envs() * s.env.num_robots()}, s.env.num_candidates(), torch::kLong);
    joint.index_put_({st.rows}, st.actions);
    st.decision.input = {s.env.claimed_states(st.rows, joint), b.head.index_select(0, st.rows),
                         b.mask.index_select(0, st.rows)};
    st.result = s.env.step(joint);
    s.learner.on_step(s.env, st);
    steps.push_back(st);
  }
  ASSERT_GT(s.replay.size(), 0);
  const auto stored = s.replay.get(torch::arange(s.replay.size()));
  int64_t multi = 0;
  for (int64_t j = 0; j < stored.size(); ++j) {
    const int64_t m = (stored.curiosity_action[j] >= 0).sum().item<int64_t>();
    ASSERT_GE(m, 1);
    multi += m > 1;
    EXPECT_TRUE(torch::equal(stored.curiosity_obs[j][0], stored.state[j])) << j;
    EXPECT_TRUE(torch::equal(stored.curiosity_obs[j][m], stored.next_state[j])) << j;
    EXPECT_EQ(stored.curiosity_action[j][0].item<int64_t>(), stored.action[j].item<int64_t>()) << j;
    // The window's inner observations are decision states of the same robot.
    for (int64_t k = 1; k < m; ++k) {
      bool found = false;
      for (const auto& st : steps)
        for (int64_t r = 0; r < st.rows.numel() && !found; ++r)
          found = torch::equal(st.decision.input.state[r], stored.curiosity_obs[j][k]);
      EXPECT_TRUE(found) << j << " " << k;
    }
  }
  EXPECT_GT(multi, 0);  // some rows sum more than one step
}
