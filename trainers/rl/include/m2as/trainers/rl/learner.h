// What `m2as train` learns from (docs/design.md#dqn, #replay, #distributed): a rollout observer
// that stores every joint step's transitions (1-step, n-step, slot-permuted copies) in the
// replay and runs the updates that follow the step, in lockstep with the other ranks of a
// distributed run.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "m2as/agents/dqn_agent.h"
#include "m2as/agents/n_step.h"
#include "m2as/agents/replay.h"
#include "m2as/trainers/evaluation/rollout.h"
#include "m2as/trainers/rl/curiosity_probe.h"
#include "m2as/trainers/rl/rl_config.h"
#include "m2as/trainers/run/process_group.h"

namespace m2as::trainers {

/// What one round's updates add up to on this rank (sums over the updates; their means go to
/// metrics.csv).
struct LearningSums {
  int64_t steps = 0;    ///< joint steps of the round's episodes
  int64_t updates = 0;  ///< gradient updates of the round
  double loss = 0, mean_q = 0, mean_abs_td = 0, reward_loss = 0, grad_norm = 0;
  /// curiosity.icm: the ICM's losses and the mean intrinsic return its DQN batches gained.
  double icm_loss = 0, icm_inverse_loss = 0, icm_forward_loss = 0, intrinsic_return = 0;
};

/// Observer of the training rollout. Per joint step: the deciding rows' transitions, with the
/// reward the config names (the robot's own, or its world's team reward), into the replay;
/// n-step returns through one accumulator per row of the batch; `train.slot_permutations`
/// reordered copies (stored, not counted); then, once the replay holds `train.learning_starts`
/// transitions and a batch, `train.updates_per_step` updates. With `env.decide_in_turn` a robot's next state is
/// the one it decides on at its next decision, which holds that step's claims: a transition whose robot goes on waits
/// for the next step (docs/design.md#in-turn). With agent.vdn the rows of a world are joined into one team row
/// (agents::join_team; docs/design.md#vdn) and n-step returns run per world. With the curiosity module
/// (docs/design.md#curiosity) every row carries its observation window, every DQN batch gains the ICM's intrinsic
/// return and the ICM trains after each DQN update; `curiosity.information: false` stores the travel cost alone as the
/// reward, and `curiosity.end_reward` holds a robot's last transition until its world's episode is over.
///
/// In a distributed run every joint step is one global step at which all ranks agree (one small
/// allreduce) whether each replay is ready and whether any rank still plays; a rank whose worlds
/// are done keeps taking part in the updates (on its own replay) until every rank's are, and
/// ε's clock counts every rank's decisions. Single process: it learns when the replay is ready.
class Learner : public RolloutObserver {
 public:
  /// `num_rows` is E · K, the rows of the environment's batch; `checkpoint` is the file a failed
  /// update names as the last good one.
  Learner(const RLConfig& config, agents::DQNAgent& agent, agents::ReplayBuffer& replay, int num_rows,
          ProcessGroup& group, std::string checkpoint, agents::Curiosity* curiosity = nullptr);

  /// Before round `round` (from 0): the round's sums start at zero.
  void start_round(int64_t round);
  void on_step(const envs::PerceivedEnv& env, const RolloutStep& step) override;
  /// After this rank's rollout: the updates of the global steps at which other ranks still play.
  void finish_round();

  /// The sums of the round so far.
  const LearningSums& round_sums() const { return sums_; }
  /// Transitions stored (slot-permuted copies aside) since the replay was empty: the replay's
  /// size when the learner was made (a resumed run's) plus what it stored since.
  int64_t transitions() const { return transitions_; }

 private:
  /// One global step: whether to learn now.
  bool sync(bool playing);
  void learn();
  /// Stores transitions `t` of batch rows `rows` (1-step, n-step, permuted copies).
  void store(const envs::PerceivedEnv& env, const agents::Transitions& t, const torch::Tensor& rows, int64_t step);
  /// Stores per-robot rows, holding (curiosity.end_reward) the terminal ones whose world goes on.
  void deliver(const envs::PerceivedEnv& env, const agents::Transitions& t, const torch::Tensor& rows, int64_t step,
               const envs::StepResult& result);
  /// curiosity.end_reward: the held rows whose world's episode is over now, with their end reward, into the replay.
  void release_held(const envs::PerceivedEnv& env, const envs::StepResult& result, int64_t step);
  /// curiosity.end_reward per PoI the class belief of each row's world classifies correctly, float [R].
  torch::Tensor end_rewards(const envs::PerceivedEnv& env, const torch::Tensor& rows) const;
  /// agent.vdn: the step's transitions `t` (rows `rows`, robots' done flags `robot_done`) as team rows, one per world.
  void store_team(const envs::PerceivedEnv& env, const RolloutStep& step, const agents::Transitions& t,
                  const torch::Tensor& rows, const torch::Tensor& robot_done);

  const RLConfig& cfg_;
  agents::DQNAgent& agent_;
  agents::ReplayBuffer& replay_;
  ProcessGroup& group_;
  std::string checkpoint_;
  std::vector<agents::NStepAccumulator> accumulators_;
  agents::Transitions pending_;    // decide_in_turn: the last step's transitions of robots that go on …
  torch::Tensor pending_rows_;     // … and their batch rows (VDN: every row of a world that goes on …
  torch::Tensor pending_goes_on_;  // … and which of them wait for their next state)
  agents::Curiosity* curiosity_;
  CuriosityObservations readings_{CuriosityInput::kReadings};  // curiosity.input readings
  agents::Transitions held_;  // curiosity.end_reward: terminal rows waiting for their world's end …
  torch::Tensor held_rows_;   // … and their batch rows
  int64_t round_ = 0, transitions_ = 0, synced_decisions_ = 0;
  LearningSums sums_;
};

}  // namespace m2as::trainers
