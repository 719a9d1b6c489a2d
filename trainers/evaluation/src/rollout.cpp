// The one rollout loop of docs/design.md#evaluation.
#include "m2as/trainers/evaluation/rollout.h"

#include <algorithm>
#include <chrono>

#include "m2as/core/error.h"

namespace m2as::trainers {
namespace {

// The draws of the gain estimates a policy acts on: independent of the evaluator's (draws 0),
// so that `greedy` is not scored against its own estimate.
constexpr uint64_t kPolicyDraws = 1;
// The draws of the evaluator's second, independent estimate (ObserverNeeds::belief_check).
constexpr uint64_t kCheckDraws = 3;

// Adds the seconds since the last lap to one part of `times` (nothing without times).
class Stopwatch {
 public:
  explicit Stopwatch(RolloutTimes* times) : times_(times), last_(std::chrono::steady_clock::now()) {}
  void lap(double RolloutTimes::*part) {
    if (!times_) return;
    const auto now = std::chrono::steady_clock::now();
    times_->*part += std::chrono::duration<double>(now - last_).count();
    last_ = now;
  }

 private:
  RolloutTimes* times_;
  std::chrono::steady_clock::time_point last_;
};

// The rows of `d` at `positions` (int64 [P]): every defined tensor of the decision; the privileged part into `p`.
agents::Decision rows_of(const agents::Decision& d, const torch::Tensor& positions, agents::PrivilegedInfo& p) {
  auto pick = [&](const torch::Tensor& t) { return t.defined() ? t.index_select(0, positions) : t; };
  agents::Decision out;
  out.input = {pick(d.input.state), pick(d.input.head), pick(d.input.mask)};
  out.candidates = {pick(d.candidates.visits), pick(d.candidates.distance), pick(d.candidates.belief_gain),
                    pick(d.candidates.tour), pick(d.candidates.legs)};
  if (d.privileged) {
    p = {pick(d.privileged->expected_gain), pick(d.privileged->needed)};
    out.privileged = &p;
  }
  return out;
}

// decide_in_turn (docs/design.md#in-turn): robot 0 of every world decides first, then robot 1 on a state that holds
// robot 0's choice, and so on; `s.decision.input.state` becomes the states the robots decided on.
torch::Tensor act_in_turn(const envs::PerceivedEnv& env, agents::Policy& policy, RolloutStep& s) {
  const int E = env.num_envs(), K = env.num_robots();
  auto chosen = torch::full({E * K}, env.num_candidates(), torch::kLong);
  auto actions = torch::empty({s.rows.numel()}, torch::kLong);
  auto state = s.decision.input.state.clone();
  const auto robot = s.rows.remainder(K);
  for (int k = 0; k < K; ++k) {
    const auto positions = (robot == k).nonzero().flatten();
    if (positions.numel() == 0) continue;
    const auto rows = s.rows.index_select(0, positions);
    agents::PrivilegedInfo privileged;
    auto d = rows_of(s.decision, positions, privileged);
    d.input.state = env.claimed_states(rows, chosen);
    const auto a = policy.act(d);
    chosen.index_put_({rows}, a);
    actions.index_put_({positions}, a);
    state.index_put_({positions}, d.input.state);
  }
  s.decision.input.state = state;
  return actions;
}

// The policy's inputs for s.rows besides its PolicyInput, as its needs() ask (the candidates' distances and visits also
// when `candidates`); `privileged_all` [E·K, I]: the privileged gains when already estimated for the observers.
void policy_inputs(envs::PerceivedEnv& env, const agents::PolicyNeeds& needs, bool candidates,
                   const torch::Tensor& privileged_all, RolloutStep& s, agents::PrivilegedInfo& privileged) {
  const envs::RobotBatch& b = env.batch();
  const auto& rows = s.rows;
  if (candidates || needs.candidates) {
    s.decision.candidates.visits = b.candidate_visits.index_select(0, rows);
    s.decision.candidates.distance = b.candidate_distance.index_select(0, rows);
  }
  if (needs.belief_gain)
    s.decision.candidates.belief_gain =
        env.expected_gains(envs::GainEstimate::kBelief, kPolicyDraws).index_select(0, rows);
  if (needs.tour) s.decision.candidates.tour = env.tour_lengths().index_select(0, rows);
  if (needs.legs) s.decision.candidates.legs = env.candidate_legs().index_select(0, rows);
  if (needs.privileged) {
    privileged.expected_gain =
        s.privileged_gain.defined()
            ? s.privileged_gain
            : (privileged_all.defined() ? privileged_all : env.expected_gains(envs::GainEstimate::kPrivileged))
                  .index_select(0, rows);
    privileged.needed = b.candidate_needed.index_select(0, rows);
    s.decision.privileged = &privileged;
  }
}

// The policy's actions for s.rows: all at once, or the robots in turn (decide_in_turn).
torch::Tensor act(const envs::PerceivedEnv& env, agents::Policy& policy, RolloutStep& s) {
  return env.options().decide_in_turn() ? act_in_turn(env, policy, s) : policy.act(s.decision);
}

}  // namespace

torch::Tensor decide(envs::PerceivedEnv& env, agents::Policy& policy) {
  const int E = env.num_envs(), K = env.num_robots();
  auto joint = torch::full({E * K}, env.num_candidates(), torch::kLong);
  const envs::RobotBatch& b = env.batch();
  RolloutStep s;
  s.rows = b.active.nonzero().flatten();
  if (s.rows.numel() == 0) return joint;
  torch::NoGradGuard no_grad;
  s.decision.input = {b.state.index_select(0, s.rows), b.head.index_select(0, s.rows), b.mask.index_select(0, s.rows)};
  agents::PrivilegedInfo privileged;
  policy_inputs(env, policy.needs(), false, torch::Tensor(), s, privileged);
  joint.index_put_({s.rows}, act(env, policy, s));
  return joint;
}

torch::Tensor decision_positions(const envs::PerceivedEnv& env, const torch::Tensor& rows,
                                 const torch::Tensor& waiting) {
  auto position = torch::full({env.num_envs() * env.num_robots()}, -1, torch::kLong);
  position.index_put_({rows}, torch::arange(rows.numel()));
  const auto at = position.index_select(0, waiting);
  if ((at < 0).any().item<bool>())
    throw Error("a robot that was not done did not decide in the next step (decide_in_turn)");
  return at;
}

void play(envs::PerceivedEnv& env, agents::Policy& policy, const std::vector<uint64_t>& seeds, int used,
          const std::vector<RolloutObserver*>& observers, RolloutTimes* times) {
  const int E = env.num_envs(), K = env.num_robots(), I = env.num_candidates();
  Stopwatch clock(times);
  const agents::PolicyNeeds needs = policy.needs();
  bool belief_gains = false, privileged_gains = false, belief_check = false, candidates = needs.candidates;
  int lattice = 0;
  for (const auto* o : observers) {
    const auto n = o->needs();
    belief_gains = belief_gains || n.belief_gains;
    privileged_gains = privileged_gains || n.privileged_gains;
    belief_check = belief_check || n.belief_check;
    candidates = candidates || n.candidates;
    lattice = std::max(lattice, n.belief_lattice);
  }
  env.reset_all(seeds);
  clock.lap(&RolloutTimes::worlds);
  for (auto* o : observers) o->on_reset(env, used);
  clock.lap(&RolloutTimes::observers);
  const auto playing = torch::arange(E * K) < used * K;
  for (int64_t step = 1;; ++step) {
    const envs::RobotBatch& b = env.batch();
    auto rows = (used == E ? b.active : b.active & playing).nonzero().flatten();
    if (rows.numel() == 0) break;
    RolloutStep s;
    agents::PrivilegedInfo privileged;
    {
      torch::NoGradGuard no_grad;  // deciding needs no autograd; observers (training) may
      s.step = step;
      s.rows = rows;
      s.decision.input = {b.state.index_select(0, rows), b.head.index_select(0, rows), b.mask.index_select(0, rows)};
      torch::Tensor privileged_all;
      if (privileged_gains || needs.privileged) privileged_all = env.expected_gains(envs::GainEstimate::kPrivileged);
      if (privileged_gains) s.privileged_gain = privileged_all.index_select(0, rows);
      if (belief_gains)
        s.belief_gain = env.expected_gains(envs::GainEstimate::kBelief, 0, lattice).index_select(0, rows);
      if (belief_check)
        s.belief_gain_check =
            env.expected_gains(envs::GainEstimate::kBelief, kCheckDraws, lattice).index_select(0, rows);
      const auto policy_start = std::chrono::steady_clock::now();
      policy_inputs(env, needs, candidates, privileged_all, s, privileged);
      s.actions = act(env, policy, s);
      if (times)
        times->policy += std::chrono::duration<double>(std::chrono::steady_clock::now() - policy_start).count();
      auto joint = torch::full({E * K}, I, torch::kLong);
      joint.index_put_({rows}, s.actions);
      clock.lap(&RolloutTimes::decide);
      s.result = env.step(joint);
      clock.lap(&RolloutTimes::env_step);
    }
    for (auto* o : observers) o->on_step(env, s);
    clock.lap(&RolloutTimes::observers);
    s.decision.privileged = nullptr;
  }
  for (auto* o : observers) o->on_end(env, used);
  clock.lap(&RolloutTimes::observers);
}

void play_episodes(envs::PerceivedEnv& env, agents::Policy& policy, int64_t episodes, uint64_t first_seed,
                   const std::vector<RolloutObserver*>& observers, RolloutTimes* times) {
  const int E = env.num_envs();
  for (int64_t start = 0; start < episodes; start += E) {
    const int used = static_cast<int>(std::min<int64_t>(E, episodes - start));
    std::vector<uint64_t> seeds(E);
    for (int e = 0; e < E; ++e) seeds[e] = first_seed + static_cast<uint64_t>(start + std::min(e, used - 1));
    play(env, policy, seeds, used, observers, times);
  }
}

}  // namespace m2as::trainers
