// The learner of `m2as train` (docs/design.md#dqn, #replay, #distributed).
#include "m2as/trainers/rl/learner.h"

#include <fmt/format.h>

#include <algorithm>
#include <filesystem>

#include "m2as/agents/joint_transitions.h"
#include "m2as/core/error.h"
#include "m2as/core/random.h"
#include "m2as/trainers/rl/slot_permutation.h"

namespace m2as::trainers {

namespace {

// The PoIs of world `env` whose class belief's most probable class is their true one.
int64_t correctly_classified(const envs::PerceivedEnv& env, int e) {
  const auto belief = env.class_log_belief(e);
  if (!belief.defined()) throw Error("train: curiosity.end_reward needs the class belief (a run fitted without one)");
  const auto guess = belief.argmax(1).contiguous();
  const auto& objects = env.world(e).objects;
  int64_t right = 0;
  for (size_t n = 0; n < objects.size(); ++n) right += guess.data_ptr<int64_t>()[n] == objects[n].class_id;
  return right;
}

}  // namespace

Learner::Learner(const RLConfig& config, agents::DQNAgent& agent, agents::ReplayBuffer& replay, int num_rows,
                 ProcessGroup& group, std::string checkpoint, agents::Curiosity* curiosity)
    : cfg_(config),
      agent_(agent),
      replay_(replay),
      group_(group),
      checkpoint_(std::move(checkpoint)),
      curiosity_(curiosity) {
  if (config.curiosity.icm() != (curiosity != nullptr))
    throw Error("train: curiosity.icm and the learner's curiosity module disagree");
  for (int r = 0; r < num_rows; ++r) accumulators_.emplace_back(replay.options());
  transitions_ = replay.size();
  synced_decisions_ = agent.decisions();
}

void Learner::start_round(int64_t round) {
  round_ = round;
  sums_ = LearningSums{};
}

void Learner::finish_round() {
  while (sync(false)) learn();
}

void Learner::on_step(const envs::PerceivedEnv& env, const RolloutStep& s) {
  sums_.steps = s.step;
  const int K = env.num_robots();
  const auto& rows = s.rows;
  const auto& res = s.result;
  const auto& next = env.batch();
  agents::Transitions t;
  t.state = s.decision.input.state;
  t.head = s.decision.input.head;
  t.action = s.actions;
  const auto team = cfg_.env.team_reward();
  t.reward = team == envs::TeamReward::kIndividual   ? res.robot_reward.index_select(0, rows)
             : team == envs::TeamReward::kDifference ? res.difference_reward.index_select(0, rows)
                                                     : res.team_reward.index_select(0, torch::div(rows, K, "floor"));
  auto done = res.robot_done.index_select(0, rows);
  t.next_state = next.state.index_select(0, rows);
  t.next_mask = next.mask.index_select(0, rows) & done.logical_not().unsqueeze(1);
  t.done = done.to(torch::kFloat);
  if (!cfg_.curiosity.information()) t.reward = -res.travel_cost.index_select(0, rows);  // individual only
  if (curiosity_) {  // the 1-step window; the policy state's o_{t+1} is the next state, known in store()
    t.curiosity_action = s.actions.unsqueeze(1);
    t.curiosity_mask = s.decision.input.mask.unsqueeze(1);
    if (cfg_.curiosity.input() == CuriosityInput::kReadings) t.curiosity_obs = readings_.window(env, s, {});
  }
  if (held_.size() > 0) release_held(env, res, s.step);
  if (cfg_.replay.candidate_rewards()) {  // the reward head's targets (read_rl_config checks the env makes them)
    t.candidate_reward = res.candidate_reward.index_select(0, rows);
    t.candidate_valid = res.candidate_valid.index_select(0, rows);
  }
  if (cfg_.agent.vdn_robots() > 0) {
    store_team(env, s, t, rows, done);
  } else if (!env.options().decide_in_turn()) {
    deliver(env, t, rows, s.step, res);
  } else {
    // The last step's waiting transitions get the states their robots decided on now (with this step's claims).
    if (pending_.size() > 0) {
      const auto at = decision_positions(env, rows, pending_rows_);
      pending_.next_state = s.decision.input.state.index_select(0, at);
      pending_.next_mask = s.decision.input.mask.index_select(0, at);
      store(env, pending_, pending_rows_, s.step - 1);
    }
    const auto ends = done.nonzero().flatten(), goes_on = done.logical_not().nonzero().flatten();
    if (ends.numel() > 0) deliver(env, t.index_select(ends), rows.index_select(0, ends), s.step, res);
    pending_ = goes_on.numel() > 0 ? t.index_select(goes_on) : agents::Transitions{};
    pending_rows_ = rows.index_select(0, goes_on);
  }
  if (sync(true)) learn();
}

// VDN: the step's rows joined per world (docs/design.md#vdn). With decide_in_turn a world's team row waits for the next
// step while any of its robots goes on: those robots' next states are the states they decide on then.
void Learner::store_team(const envs::PerceivedEnv& env, const RolloutStep& s, const agents::Transitions& t,
                         const torch::Tensor& rows, const torch::Tensor& robot_done) {
  const int K = env.num_robots();
  const int64_t heads = agent_.options().network().num_heads();
  // `world_done`: per row, whether its world's episode ended with the rows' step.
  auto store_joined = [&](const agents::Transitions& part, const torch::Tensor& part_rows,
                          const torch::Tensor& world_done, int64_t step) {
    torch::Tensor worlds;
    auto joint = agents::join_team(part, part_rows, K, heads, world_done, &worlds);
    if (joint.size() > 0) store(env, joint, worlds, step);
  };
  const auto world_done = s.result.done.index_select(0, torch::div(rows, K, "floor"));
  if (!env.options().decide_in_turn()) return store_joined(t, rows, world_done, s.step);
  if (pending_.size() > 0) {  // the last step's worlds went on: their rows are not terminal
    const auto waits = pending_goes_on_.nonzero().flatten();
    const auto from = decision_positions(env, rows, pending_rows_.index_select(0, waits));
    pending_.next_state.index_copy_(0, waits, s.decision.input.state.index_select(0, from));
    pending_.next_mask.index_copy_(0, waits, s.decision.input.mask.index_select(0, from));
    store_joined(pending_, pending_rows_, torch::zeros({pending_rows_.numel()}, torch::kBool), s.step - 1);
  }
  // Worlds that ended now are complete; the others wait, all their rows together.
  const auto now = world_done.nonzero().flatten(), later = world_done.logical_not().nonzero().flatten();
  if (now.numel() > 0)
    store_joined(t.index_select(now), rows.index_select(0, now), world_done.index_select(0, now), s.step);
  pending_ = later.numel() > 0 ? t.index_select(later) : agents::Transitions{};
  pending_rows_ = rows.index_select(0, later);
  pending_goes_on_ = robot_done.index_select(0, later).logical_not();
}

void Learner::deliver(const envs::PerceivedEnv& env, const agents::Transitions& t, const torch::Tensor& rows,
                      int64_t step, const envs::StepResult& result) {
  if (cfg_.curiosity.end_reward() <= 0) return store(env, t, rows, step);
  const int K = env.num_robots();
  const auto world_over = result.done.index_select(0, torch::div(rows, K, "floor"));
  const auto terminal = t.done > 0.5;
  const auto waits = terminal.logical_and(world_over.logical_not());
  const auto now = waits.logical_not().nonzero().flatten(), later = waits.nonzero().flatten();
  if (later.numel() > 0) {
    held_ = agents::cat({held_, t.index_select(later)});
    held_rows_ =
        held_rows_.defined() ? torch::cat({held_rows_, rows.index_select(0, later)}) : rows.index_select(0, later);
  }
  if (now.numel() == 0) return;
  auto ready = t.index_select(now);
  const auto ready_rows = rows.index_select(0, now);
  // The rows whose episode and world ended now are paid the end reward.
  const auto ends = terminal.index_select(0, now).logical_and(world_over.index_select(0, now)).nonzero().flatten();
  if (ends.numel() > 0) ready.reward.index_add_(0, ends, end_rewards(env, ready_rows.index_select(0, ends)));
  store(env, ready, ready_rows, step);
}

void Learner::release_held(const envs::PerceivedEnv& env, const envs::StepResult& result, int64_t step) {
  const auto over = result.done.index_select(0, torch::div(held_rows_, env.num_robots(), "floor"));
  const auto now = over.nonzero().flatten(), later = over.logical_not().nonzero().flatten();
  if (now.numel() == 0) return;
  auto ready = held_.index_select(now);
  const auto ready_rows = held_rows_.index_select(0, now);
  ready.reward = ready.reward + end_rewards(env, ready_rows);
  held_ = later.numel() > 0 ? held_.index_select(later) : agents::Transitions{};
  held_rows_ = held_rows_.index_select(0, later);
  store(env, ready, ready_rows, step);
}

torch::Tensor Learner::end_rewards(const envs::PerceivedEnv& env, const torch::Tensor& rows) const {
  const int K = env.num_robots();
  auto out = torch::zeros({rows.numel()});
  const auto r = rows.accessor<int64_t, 1>();
  for (int64_t j = 0; j < rows.numel(); ++j) {
    const int e = static_cast<int>(r[j] / K);
    out[j] = cfg_.curiosity.end_reward() * static_cast<double>(correctly_classified(env, e));
  }
  return out;
}

void Learner::store(const envs::PerceivedEnv& env, const agents::Transitions& given, const torch::Tensor& rows,
                    int64_t step) {
  agents::Transitions t = given;
  if (curiosity_ && !t.curiosity_obs.defined())  // curiosity.input state: (s_t, s_{t+1})
    t.curiosity_obs = torch::stack({t.state, t.next_state}, 1);
  if (cfg_.train.slot_permutations() > 0)  // augmented copies go to the replay, not into the counts
    replay_.add(permuted_copies(env, t, cfg_.train.slot_permutations(),
                                derive_seed(cfg_.seed, static_cast<uint64_t>(round_ * 4096 + step))));
  if (cfg_.replay.n_step() == 1) {
    replay_.add(t);
    transitions_ += rows.numel();
  } else {
    std::vector<agents::Transitions> ready;
    const auto rows_cpu = rows.accessor<int64_t, 1>();
    for (int64_t j = 0; j < rows.numel(); ++j) {
      auto out = accumulators_[rows_cpu[j]].push(t.index_select(torch::tensor({j})));
      if (out.size() > 0) ready.push_back(out);
    }
    auto batch = agents::cat(ready);
    if (batch.size() > 0) {
      replay_.add(batch);
      transitions_ += batch.size();
    }
  }
}

bool Learner::sync(bool playing) {
  const bool ready = replay_.size() >= std::max<int64_t>(cfg_.train.learning_starts(), cfg_.agent.batch_size());
  if (!group_.distributed()) return playing && ready;
  auto v = torch::tensor(
      {playing ? 1.0 : 0.0, ready ? 1.0 : 0.0, static_cast<double>(agent_.decisions() - synced_decisions_)},
      torch::kDouble);
  group_.allreduce_sum({v});
  synced_decisions_ += static_cast<int64_t>(v[2].item<double>());
  agent_.set_decisions(synced_decisions_);
  return v[0].item<double>() > 0 && v[1].item<double>() == group_.world_size();
}

void Learner::learn() {
  const auto stopped = [&](const std::string& what) {
    throw Error(fmt::format("train: round {}: {}; stopped, the last good checkpoint {} is kept", round_ + 1, what,
                            std::filesystem::exists(checkpoint_) ? checkpoint_ : std::string("(none yet)")));
  };
  for (int64_t u = 0; u < cfg_.train.updates_per_step(); ++u) {
    agents::DQNUpdate upd;
    try {
      if (!curiosity_) {
        upd = agent_.train_step(replay_);
      } else {  // the intrinsic return of the ICM as it is now, then the ICM learns (docs/design.md#curiosity)
        upd = agent_.train_step(replay_, [&](agents::Transitions& batch) {
          const auto intrinsic = curiosity_->intrinsic_returns(batch, agent_.options().gamma());
          sums_.intrinsic_return += intrinsic.mean().item<double>();
          batch.reward = batch.reward + intrinsic;
        });
        const auto icm = curiosity_->train_step(replay_);
        sums_.icm_loss += icm.loss;
        sums_.icm_inverse_loss += icm.inverse_loss;
        sums_.icm_forward_loss += icm.forward_loss;
      }
    } catch (const Error& e) {
      stopped(e.what());
    } catch (const c10::Error& e) {  // a module's own check (the ICM's)
      stopped(e.what_without_backtrace());
    }
    sums_.loss += upd.loss;
    sums_.mean_q += upd.mean_q;
    sums_.mean_abs_td += upd.mean_abs_td;
    sums_.reward_loss += upd.reward_loss;
    sums_.grad_norm += upd.grad_norm;
    ++sums_.updates;
  }
}

}  // namespace m2as::trainers
