// Tests of trainers/evaluation/src/rollout.cpp, the one rollout loop of docs/design.md#evaluation: what observers
// see (one reset, one step per joint step with the rows and actions the policy decided on, one
// end), what a policy is given for each of its needs (and nothing more), and play_episodes'
// chunks of E worlds.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iostream>
#include <string>
#include <vector>

#include "envs/perceived/perceived_env_util.h"
#include "m2as/agents/baselines.h"
#include "m2as/agents/policy.h"
#include "m2as/envs/perceived/perceived_env.h"
#include "m2as/torch_modules/naive_bayes.h"
#include "m2as/trainers/evaluation/policy_evaluation.h"
#include "m2as/trainers/evaluation/rollout.h"

using namespace m2as;
using namespace m2as::trainers;
using m2as::testing::env_vae;
using m2as::testing::small_env_options;

namespace {

/// What a policy was given in one call of act().
struct Given {
  int64_t rows = 0;
  bool privileged = false;
  torch::Tensor expected_gain, needed;  ///< of the privileged info, when given
  torch::Tensor visits, distance, belief_gain;
  torch::Tensor actions;  ///< what it returned
};

/// Acts on the first valid action of every row (a candidate while there is one, else NOP) and
/// records what it was given; its needs are the test's.
class RecordingPolicy : public agents::Policy {
 public:
  explicit RecordingPolicy(agents::PolicyNeeds needs = {}) : needs_(needs) {}
  torch::Tensor act(const agents::Decision& d) override {
    Given g;
    g.rows = d.input.state.size(0);
    g.privileged = d.privileged != nullptr;
    if (d.privileged) g.expected_gain = d.privileged->expected_gain.clone(), g.needed = d.privileged->needed.clone();
    g.visits = d.candidates.visits;
    g.distance = d.candidates.distance;
    g.belief_gain = d.candidates.belief_gain;
    g.actions = d.input.mask.to(torch::kLong).argmax(1);  // the first true entry
    given.push_back(g);
    return g.actions;
  }
  std::string name() const override { return "recording"; }
  agents::PolicyNeeds needs() const override { return needs_; }

  std::vector<Given> given;

 private:
  agents::PolicyNeeds needs_;
};

/// Records every event and checks each step against the batch the rollout decided on (the one
/// after the previous event).
class RecordingObserver : public RolloutObserver {
 public:
  explicit RecordingObserver(bool gains = false) : gains_(gains) {}
  ObserverNeeds needs() const override { return {/*belief_gains=*/gains_, /*privileged_gains=*/gains_}; }

  void on_reset(const envs::PerceivedEnv& env, int used) override {
    resets.push_back(used);
    std::vector<uint64_t> s;
    for (int e = 0; e < env.num_envs(); ++e) s.push_back(env.seed(e));
    seeds.push_back(s);
    remember(env);
  }

  void on_step(const envs::PerceivedEnv& env, const RolloutStep& s) override {
    const int64_t E = env.num_envs(), K = env.num_robots(), I = env.num_candidates();
    steps.push_back(s.step);
    // The deciding rows are the robots that were active (in the playing worlds), and the policy
    // saw exactly their state, head and mask.
    auto expected_rows = (active_ & (torch::arange(E * K) < resets.back() * K)).nonzero().flatten();
    EXPECT_TRUE(torch::equal(s.rows, expected_rows)) << "step " << s.step;
    EXPECT_TRUE(torch::equal(s.decision.input.state, state_.index_select(0, s.rows))) << "step " << s.step;
    EXPECT_TRUE(torch::equal(s.decision.input.head, head_.index_select(0, s.rows))) << "step " << s.step;
    EXPECT_TRUE(torch::equal(s.decision.input.mask, mask_.index_select(0, s.rows))) << "step " << s.step;
    // One action per deciding row, each valid under its mask.
    ASSERT_EQ(s.actions.size(0), s.rows.size(0));
    EXPECT_TRUE(s.decision.input.mask.gather(1, s.actions.unsqueeze(1)).all().item<bool>()) << "step " << s.step;
    EXPECT_EQ(s.result.robot_reward.size(0), E * K);
    privileged_seen.push_back(s.decision.privileged != nullptr);
    if (s.decision.privileged) {
      EXPECT_TRUE(torch::equal(s.decision.privileged->needed, needed_.index_select(0, s.rows)));
    }
    if (s.decision.candidates.visits.defined()) {
      EXPECT_TRUE(torch::equal(s.decision.candidates.visits, visits_.index_select(0, s.rows)));
      EXPECT_TRUE(torch::equal(s.decision.candidates.distance, distance_.index_select(0, s.rows)));
    }
    gains_defined.push_back(s.belief_gain.defined() && s.privileged_gain.defined());
    if (s.belief_gain.defined()) {
      EXPECT_EQ(s.belief_gain.sizes(), (c10::IntArrayRef{s.rows.size(0), I}));
      EXPECT_EQ(s.privileged_gain.sizes(), (c10::IntArrayRef{s.rows.size(0), I}));
    }
    actions.push_back(s.actions.clone());
    rows.push_back(s.rows.clone());
    remember(env);
  }

  void on_end(const envs::PerceivedEnv& env, int used) override {
    ends.push_back(used);
    int most = 0;
    for (int e = 0; e < used; ++e) most = std::max(most, env.stats(e).steps);
    steps_of_chunk.push_back(most);
    // Nobody of the playing worlds decides any more.
    const auto playing = torch::arange(env.num_envs() * env.num_robots()) < used * env.num_robots();
    EXPECT_FALSE((env.batch().active & playing).any().item<bool>());
  }

  std::vector<int> resets, ends, steps_of_chunk;
  std::vector<std::vector<uint64_t>> seeds;
  std::vector<int64_t> steps;
  std::vector<bool> privileged_seen, gains_defined;
  std::vector<torch::Tensor> actions, rows;

 private:
  void remember(const envs::PerceivedEnv& env) {
    const auto& b = env.batch();
    active_ = b.active.clone(), state_ = b.state.clone(), head_ = b.head.clone(), mask_ = b.mask.clone();
    visits_ = b.candidate_visits.clone(), distance_ = b.candidate_distance.clone();
    needed_ = b.candidate_needed.clone();
  }

  bool gains_;
  torch::Tensor active_, state_, head_, mask_, visits_, distance_, needed_;
};

}  // namespace

TEST(Rollout, AnObserverSeesOneResetOneStepPerJointStepAndOneEnd) {
  envs::PerceivedEnv env(small_env_options(4), env_vae(), 2);
  RecordingPolicy policy;
  RecordingObserver observer;
  play(env, policy, {11, 12}, 2, {&observer});
  EXPECT_EQ(observer.resets, std::vector<int>{2});
  EXPECT_EQ(observer.ends, std::vector<int>{2});
  ASSERT_EQ(observer.steps_of_chunk.size(), 1u);
  const int T = observer.steps_of_chunk[0];
  ASSERT_GE(T, 2);
  // One on_step per joint step, numbered 1..T, with the actions the policy returned.
  ASSERT_EQ(static_cast<int>(observer.steps.size()), T);
  for (int t = 0; t < T; ++t) EXPECT_EQ(observer.steps[t], t + 1);
  ASSERT_EQ(policy.given.size(), observer.actions.size());
  for (size_t t = 0; t < policy.given.size(); ++t) {
    EXPECT_TRUE(torch::equal(policy.given[t].actions, observer.actions[t])) << "step " << t + 1;
    EXPECT_EQ(policy.given[t].rows, observer.actions[t].size(0));
  }
  EXPECT_EQ(env.seed(0), 11u);
  EXPECT_EQ(env.seed(1), 12u);
  // Several observers see the same events.
  RecordingObserver first, second;
  play(env, policy, {11, 12}, 2, {&first, &second});
  EXPECT_EQ(first.steps, second.steps);
  EXPECT_EQ(first.steps, observer.steps);
}

TEST(Rollout, APolicyThatAsksNothingGetsOnlyItsInput) {
  envs::PerceivedEnv env(small_env_options(4), env_vae(), 1);
  RecordingPolicy policy;
  RecordingObserver observer;
  play(env, policy, {5}, 1, {&observer});
  ASSERT_FALSE(policy.given.empty());
  for (const auto& g : policy.given) {
    EXPECT_FALSE(g.privileged);
    EXPECT_FALSE(g.visits.defined());
    EXPECT_FALSE(g.distance.defined());
    EXPECT_FALSE(g.belief_gain.defined());
  }
  for (bool p : observer.privileged_seen) EXPECT_FALSE(p);
  // Nor do observers that ask for nothing get the evaluator's gains.
  for (bool g : observer.gains_defined) EXPECT_FALSE(g);
}

TEST(Rollout, EachNeedGetsItsFieldAndOnlyThat) {
  envs::PerceivedEnv env(small_env_options(4), env_vae(), 1);
  const int64_t I = env.num_candidates();
  {
    agents::PolicyNeeds needs;
    needs.privileged = true;
    RecordingPolicy policy(needs);
    RecordingObserver observer;
    play(env, policy, {5}, 1, {&observer});
    ASSERT_FALSE(policy.given.empty());
    for (const auto& g : policy.given) {
      ASSERT_TRUE(g.privileged);
      EXPECT_EQ(g.expected_gain.sizes(), (c10::IntArrayRef{g.rows, I}));
      EXPECT_EQ(g.needed.sizes(), (c10::IntArrayRef{g.rows, I}));
      EXPECT_EQ(g.needed.scalar_type(), torch::kBool);
      EXPECT_FALSE(g.visits.defined() || g.distance.defined() || g.belief_gain.defined());
    }
    for (bool p : observer.privileged_seen) EXPECT_TRUE(p);  // and observers see what it was given
  }
  {
    agents::PolicyNeeds needs;
    needs.candidates = true;
    RecordingPolicy policy(needs);
    RecordingObserver observer;  // checks visits and distance against the batch
    play(env, policy, {5}, 1, {&observer});
    ASSERT_FALSE(policy.given.empty());
    for (const auto& g : policy.given) {
      EXPECT_FALSE(g.privileged);
      EXPECT_EQ(g.visits.sizes(), (c10::IntArrayRef{g.rows, I}));
      EXPECT_EQ(g.distance.sizes(), (c10::IntArrayRef{g.rows, I}));
      EXPECT_FALSE(g.belief_gain.defined());
    }
  }
  {
    agents::PolicyNeeds needs;
    needs.belief_gain = true;
    RecordingPolicy policy(needs);
    RecordingObserver observer(/*gains=*/true);
    play(env, policy, {5}, 1, {&observer});
    ASSERT_FALSE(policy.given.empty());
    for (const auto& g : policy.given) {
      EXPECT_FALSE(g.privileged);
      EXPECT_FALSE(g.visits.defined() || g.distance.defined());
      ASSERT_TRUE(g.belief_gain.defined());
      EXPECT_EQ(g.belief_gain.sizes(), (c10::IntArrayRef{g.rows, I}));
    }
    // An observer that asks for the gains gets both estimates at every step.
    ASSERT_FALSE(observer.gains_defined.empty());
    for (bool d : observer.gains_defined) EXPECT_TRUE(d);
  }
}

TEST(Rollout, PlayEpisodesCoversTheEpisodesInChunksOfTheWorlds) {
  envs::PerceivedEnv env(small_env_options(3), env_vae(), 2);
  RecordingPolicy policy;
  RecordingObserver observer;  // checks that only the used worlds' robots decide
  play_episodes(env, policy, 5, 100, {&observer});
  // 5 episodes on E = 2 worlds: chunks of 2, 2 and 1, on seeds 100..104; the last chunk's spare
  // world repeats its seed and does not play.
  EXPECT_EQ(observer.resets, (std::vector<int>{2, 2, 1}));
  EXPECT_EQ(observer.ends, (std::vector<int>{2, 2, 1}));
  EXPECT_EQ(observer.seeds, (std::vector<std::vector<uint64_t>>{{100, 101}, {102, 103}, {104, 104}}));
  // Every chunk played until no robot decided: its on_steps are the most steps of its worlds.
  int total = 0;
  for (int s : observer.steps_of_chunk) total += s;
  EXPECT_EQ(static_cast<int>(observer.steps.size()), total);
  // In the last chunk only world 0's robots decide (rows 0..K−1), for as long as its episode lasts.
  const int K = env.num_robots();
  const int last = observer.steps_of_chunk.back();
  EXPECT_EQ(last, env.stats(0).steps);
  ASSERT_GE(last, 1);
  for (size_t t = observer.rows.size() - last; t < observer.rows.size(); ++t)
    EXPECT_LT(observer.rows[t].max().item<int64_t>(), K) << "step " << observer.steps[t];
}

TEST(Rollout, AnEvaluationWithoutThePrivilegedGainsChangesNoOtherFigure) {
  // Training's periodic evaluation leaves the privileged estimate out; every other figure must be
  // the one the full evaluation gives (the privileged draws have their own random streams).
  envs::PerceivedEnv env(small_env_options(4), env_vae(), 2);
  torch::manual_seed(1);
  torch_modules::GaussianNaiveBayes gnb;
  gnb.fit(torch::randn({200, 2}), torch::arange(200) % 4, 4);
  auto options = EvaluationOptions().episodes(3).seed(40).num_envs(2);
  agents::PolicyNeeds needs;
  needs.belief_gain = true;  // a policy that draws on the env's estimates too
  RecordingPolicy full_policy(needs), lean_policy(needs);
  RecordingObserver full_seen(/*gains=*/true);
  const auto full = evaluate_policy(env, full_policy, gnb, options, {&full_seen});
  const auto lean = evaluate_policy(env, lean_policy, gnb, options.privileged_gains(false));
  EXPECT_EQ(full.episodes, 3);
  EXPECT_GT(full.decisions, 0);
  EXPECT_EQ(lean.decisions, full.decisions);
  EXPECT_EQ(lean.accuracy.mean, full.accuracy.mean);
  EXPECT_EQ(lean.path_length.mean, full.path_length.mean);
  EXPECT_EQ(lean.team_return.mean, full.team_return.mean);
  EXPECT_EQ(lean.mia_accuracy, full.mia_accuracy);
  EXPECT_GE(full.mia_privileged, 0.0);
  EXPECT_TRUE(std::isnan(lean.mia_privileged));
  ASSERT_EQ(lean_policy.given.size(), full_policy.given.size());
  for (size_t t = 0; t < lean_policy.given.size(); ++t)
    EXPECT_TRUE(torch::equal(lean_policy.given[t].belief_gain, full_policy.given[t].belief_gain)) << "call " << t;
}

TEST(Rollout, AnObserverGetsOnlyTheGainEstimatesItAsksFor) {
  envs::PerceivedEnv env(small_env_options(4), env_vae(), 1);
  RecordingPolicy policy;
  class BeliefOnly : public RolloutObserver {
   public:
    ObserverNeeds needs() const override { return {/*belief_gains=*/true, /*privileged_gains=*/false}; }
    void on_step(const envs::PerceivedEnv&, const RolloutStep& s) override {
      belief.push_back(s.belief_gain.defined());
      privileged.push_back(s.privileged_gain.defined());
    }
    std::vector<bool> belief, privileged;
  } observer;
  play(env, policy, {5}, 1, {&observer});
  ASSERT_FALSE(observer.belief.empty());
  for (size_t t = 0; t < observer.belief.size(); ++t) {
    EXPECT_TRUE(observer.belief[t]);
    EXPECT_FALSE(observer.privileged[t]);
  }
}

TEST(Rollout, TheLatticeJudgeAgreesWithAnotherShiftOfItself) {
  // The same decisions (a policy taking the first valid action), judged with the belief gains of
  // the 377-point lattice and of 2 random draws, each checked by an estimate of the same size.
  auto options = small_env_options(6).oracle_samples(2).travel_cost(0.3);
  envs::PerceivedEnv env(options, env_vae(), 3);
  torch::manual_seed(1);
  torch_modules::GaussianNaiveBayes gnb;
  gnb.fit(torch::randn({200, 2}), torch::arange(200) % 4, 4);
  auto eo = EvaluationOptions().episodes(6).seed(50).num_envs(3).privileged_gains(false).mia_threshold(0.0);
  RecordingPolicy a, b;
  const auto rule = evaluate_policy(env, a, gnb, eo.gain_lattice(377));
  const auto draws = evaluate_policy(env, b, gnb, eo.gain_lattice(0));
  ASSERT_EQ(rule.decisions, draws.decisions);
  ASSERT_GT(rule.decisions, 30);
  EXPECT_GE(rule.mia_ceiling, 0.99);
  EXPECT_GE(rule.mia_reward_ceiling, 0.99);
  EXPECT_GE(rule.mia_ceiling, draws.mia_ceiling);
  std::cout << "estimator agreement over " << rule.decisions << " decisions: lattice " << rule.mia_ceiling
            << " (reward " << rule.mia_reward_ceiling << "), 2 draws " << draws.mia_ceiling << " (reward "
            << draws.mia_reward_ceiling << ")\n";
  // Without the check nothing is measured.
  EXPECT_TRUE(std::isnan(evaluate_policy(env, a, gnb, eo.gain_check(false)).mia_ceiling));
}

TEST(Rollout, TourObservesWhatSweepDoesOnAShorterPath) {
  // The same 12 episodes on 5 m maps: both visit every PoI with every modality; the routed one drives less in all
  // (measured: 217.8 against 223.2 m).
  envs::PerceivedEnv env(small_env_options(6), env_vae(), 4);
  const auto play_all = [&](agents::Policy& policy) {
    struct Totals : RolloutObserver {
      double path = 0;
      int observations = 0;
      void on_end(const envs::PerceivedEnv& e, int used) override {
        for (int w = 0; w < used; ++w) path += e.stats(w).path_length, observations += e.stats(w).observations;
      }
    } totals;
    play_episodes(env, policy, 12, 300, {&totals});
    return totals;
  };
  agents::TourPolicy tour;
  agents::SweepPolicy sweep;
  const auto routed = play_all(tour), nearest_first = play_all(sweep);
  EXPECT_EQ(routed.observations, 12 * 6 * 3);
  EXPECT_EQ(nearest_first.observations, 12 * 6 * 3);
  EXPECT_LT(routed.path, nearest_first.path) << "tour " << routed.path << " m, sweep " << nearest_first.path << " m";
}

TEST(Rollout, ObservationsByClassCountEveryObservationOnceAndPoolPerPoI) {
  // docs/design.md#distractor: per class, the observations of its PoIs and how many there were. The first-valid policy
  // observes every PoI with every modality (the seen PoIs leave a modality's candidates), so each PoI gets M = 3.
  envs::PerceivedEnv env(small_env_options(4), env_vae(), 2);
  torch::manual_seed(1);
  torch_modules::GaussianNaiveBayes gnb;
  gnb.fit(torch::randn({200, 2}), torch::arange(200) % 4, 4);
  RecordingPolicy policy;
  const auto r = evaluate_policy(env, policy, gnb, EvaluationOptions().episodes(6).seed(70).num_envs(2));
  ASSERT_EQ(r.outcomes.size(), 6u);
  std::vector<double> seen(4, 0.0), pois(4, 0.0);
  for (const auto& o : r.outcomes) {
    ASSERT_EQ(o.observations_by_class.size(), 4u);
    int64_t total = 0, objects = 0;
    for (int c = 0; c < 4; ++c) {
      EXPECT_EQ(o.observations_by_class[c], 3 * o.pois_by_class[c]) << "class " << c;
      total += o.observations_by_class[c], objects += o.pois_by_class[c];
      seen[c] += static_cast<double>(o.observations_by_class[c]), pois[c] += static_cast<double>(o.pois_by_class[c]);
    }
    EXPECT_EQ(total, static_cast<int64_t>(o.observations));
    EXPECT_EQ(objects, o.objects);
  }
  ASSERT_EQ(r.observations_per_poi.size(), 4u);
  for (int c = 0; c < 4; ++c)
    if (pois[c] > 0) EXPECT_DOUBLE_EQ(r.observations_per_poi[c], 3.0);
  // A team that stops at once spends nothing on any class.
  agents::StopPolicy stop;
  const auto s = evaluate_policy(env, stop, gnb, EvaluationOptions().episodes(2).seed(70).num_envs(2));
  for (double v : s.observations_per_poi)
    if (!std::isnan(v)) EXPECT_EQ(v, 0.0);
}
