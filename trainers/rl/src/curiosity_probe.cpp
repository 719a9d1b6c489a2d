// The fixed probe of first observations on which boredom is read (docs/design.md#curiosity).
#include "m2as/trainers/rl/curiosity_probe.h"

#include <set>

#include "m2as/agents/policy_registry.h"
#include "m2as/core/error.h"

namespace m2as::trainers {

torch::Tensor CuriosityObservations::window(const envs::PerceivedEnv& env, const RolloutStep& s,
                                            const torch::Tensor& next_state) {
  if (input_ == CuriosityInput::kState) return torch::stack({s.decision.input.state, next_state}, 1);
  if (!last_reading_.defined() || s.step == 1)
    last_reading_ = torch::zeros({static_cast<int64_t>(env.num_envs()) * env.num_robots(), env.reading_width()});
  const auto before = last_reading_.index_select(0, s.rows);
  const auto observed = s.actions != env.num_actions() - 1;
  const auto after = torch::where(observed.unsqueeze(1), s.result.readings.index_select(0, s.rows), before);
  last_reading_.index_copy_(0, s.rows, after);
  return torch::stack({before, after}, 1);
}

namespace {

// Keeps the step's first observations of a PoI: robots act in index order, so a robot's observation is the first
// when no robot before it (in this step or an earlier one) observed that PoI. With decide_in_turn and the policy state
// as the observation, o_{t+1} is the state the robot decides on next, with its teammates' claims (as the Learner
// stores it): a window whose robot goes on waits for the next step.
class FirstObservations : public RolloutObserver {
 public:
  FirstObservations(CuriosityInput input, bool in_turn)
      : observations_(input), wait_(in_turn && input == CuriosityInput::kState) {}
  void on_reset(const envs::PerceivedEnv& env, int /*used*/) override {
    seen_.assign(env.num_envs(), {});
    pending_ = {};
  }
  void on_step(const envs::PerceivedEnv& env, const RolloutStep& s) override {
    const int K = env.num_robots();
    if (pending_.size() > 0) {  // last step's windows of robots that went on: their next decision states
      const auto at = decision_positions(env, s.rows, pending_rows_);
      pending_.curiosity_obs.select(1, 1).copy_(s.decision.input.state.index_select(0, at));
      parts_.push_back(pending_);
      pending_ = {};
    }
    const auto next_state = env.batch().state.index_select(0, s.rows);
    const auto window = observations_.window(env, s, next_state);
    std::vector<int64_t> keep;
    const auto rows = s.rows.accessor<int64_t, 1>();
    std::vector<int> order(rows.size(0));
    for (int64_t j = 0; j < rows.size(0); ++j) order[j] = static_cast<int>(j);
    std::sort(order.begin(), order.end(), [&](int a, int b) { return rows[a] < rows[b]; });  // world, then robot
    for (int j : order) {
      const int e = static_cast<int>(rows[j] / K), k = static_cast<int>(rows[j] % K);
      const int object = env.last_events(e)[k].object;
      if (object >= 0 && seen_[e].insert(object).second) keep.push_back(j);
    }
    if (keep.empty()) return;
    const auto at = torch::tensor(keep);
    agents::Transitions t;
    t.head = s.decision.input.head.index_select(0, at);
    t.curiosity_obs = window.index_select(0, at);
    t.curiosity_action = s.actions.index_select(0, at).unsqueeze(1);
    t.curiosity_mask = s.decision.input.mask.index_select(0, at).unsqueeze(1);
    t.state = t.curiosity_obs.select(1, 0);  // sizes the rows (Transitions::size)
    const auto kept_rows = s.rows.index_select(0, at);
    information_.push_back(s.result.class_information.index_select(0, kept_rows));
    if (!wait_) return parts_.push_back(t);
    const auto goes_on = s.result.robot_done.index_select(0, kept_rows).logical_not();
    const auto now = goes_on.logical_not().nonzero().flatten(), later = goes_on.nonzero().flatten();
    if (now.numel() > 0) parts_.push_back(t.index_select(now));
    if (later.numel() > 0) {
      pending_ = t.index_select(later);
      pending_.curiosity_obs = pending_.curiosity_obs.clone();
      pending_rows_ = kept_rows.index_select(0, later);
    }
  }
  agents::Transitions windows() const { return agents::cat(parts_); }
  double mean_information() const {
    return information_.empty() ? 0.0 : torch::cat(information_).to(torch::kDouble).mean().item<double>();
  }

 private:
  CuriosityObservations observations_;
  bool wait_;
  agents::Transitions pending_;
  torch::Tensor pending_rows_;
  std::vector<std::set<int>> seen_;
  std::vector<agents::Transitions> parts_;
  std::vector<torch::Tensor> information_;
};

}  // namespace

CuriosityProbeSet CuriosityProbeSet::collect(envs::PerceivedEnv& env, const RLConfig& config, uint64_t first_seed,
                                             int64_t episodes) {
  auto nearest = agents::make_policy("nearest", agents::PolicyContext().seed(config.seed));
  FirstObservations first(config.curiosity.input(), env.options().decide_in_turn());
  play_episodes(env, *nearest, episodes, first_seed, {&first});
  CuriosityProbeSet out;
  out.windows_ = first.windows();
  out.class_information_ = first.mean_information();
  if (out.windows_.size() == 0) throw Error("train: the curiosity probe found no first observations");
  return out;
}

CuriosityProbe CuriosityProbeSet::measure(agents::Curiosity& curiosity) const {
  CuriosityProbe p;
  p.icm_reward = curiosity.step_rewards(windows_).mean().item<double>();
  p.icm_reward_used = p.icm_reward * curiosity.reward_scale();
  p.class_information = class_information_;
  return p;
}

}  // namespace m2as::trainers
