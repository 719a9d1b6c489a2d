// The one rollout loop (docs/design.md#evaluation): E worlds of the perceived environment played
// side by side by any policy, every joint step handed to observers. Training (replay storage and
// updates), evaluation (metrics, decision records) and rendering (frames) are observers of it.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <vector>

#include "m2as/agents/policy.h"
#include "m2as/envs/perceived/perceived_env.h"

namespace m2as::trainers {

/// What an observer asks the rollout to compute at every decision besides what the policy needs.
struct ObserverNeeds {
  /// The evaluator's belief-gain estimate of every candidate (draws 0): RolloutStep::belief_gain.
  bool belief_gains = false;
  /// The privileged-gain estimate of every candidate: RolloutStep::privileged_gain. It simulates
  /// real observations and costs about five times the belief estimate, so only ask when used.
  bool privileged_gains = false;
  /// Points of the lattice rule of the evaluator's belief gains (PerceivedEnv::expected_gains);
  /// 0: the environment's `oracle_samples` random draws.
  int belief_lattice = 0;
  /// A second, independent belief-gain estimate of the same size (RolloutStep::belief_gain_check):
  /// the lattice with another shift, or another set of random draws. What the evaluator's
  /// precision is measured with (docs/design.md#metrics).
  bool belief_check = false;
  /// The candidates' distances and visits (RolloutStep::decision.candidates).
  bool candidates = false;
};

/// One joint step as observers see it.
struct RolloutStep {
  int64_t step = 0;    ///< joint steps of these episodes so far, this one included
  torch::Tensor rows;  ///< int64 [B]: rows of the batch (world · K + robot) that decided
  /// What the policy was given (privileged only when it needed it); with decide_in_turn the states hold the claims
  /// each robot saw (PerceivedEnv::claimed_states).
  agents::Decision decision;
  torch::Tensor actions;            ///< int64 [B]: the actions chosen for `rows`
  torch::Tensor belief_gain;        ///< float [B, I]: the evaluator's belief gains (ObserverNeeds::belief_gains)
  torch::Tensor privileged_gain;    ///< float [B, I]: the privileged gains (ObserverNeeds::privileged_gains)
  torch::Tensor belief_gain_check;  ///< float [B, I]: the second estimate (ObserverNeeds::belief_check)
  envs::StepResult result;          ///< of the joint step (all E · K rows)
};

/// Receives the rollout's events. Every method has a do-nothing default.
class RolloutObserver {
 public:
  virtual ~RolloutObserver() = default;
  virtual ObserverNeeds needs() const { return {}; }
  /// The worlds were reset; the first `used` of them play.
  virtual void on_reset(const envs::PerceivedEnv& /*env*/, int /*used*/) {}
  /// A joint step was applied; env.batch() is the state after it.
  virtual void on_step(const envs::PerceivedEnv& /*env*/, const RolloutStep& /*step*/) {}
  /// No robot of the `used` worlds decides any more.
  virtual void on_end(const envs::PerceivedEnv& /*env*/, int /*used*/) {}
};

/// Where a rollout's wall time went, in seconds, added up over the calls it is handed to.
struct RolloutTimes {
  double worlds = 0;     ///< env.reset_all: building the worlds (map, objects, distance fields)
  double decide = 0;     ///< the policy's inputs (gain estimates included) and its act()
  double env_step = 0;   ///< env.step: driving, ray casting, embedding, fusion and reward
  double observers = 0;  ///< the observers (in training: storing transitions and the updates)
  /// The part of `decide` that is the policy's own: the inputs its needs() ask for and its act()
  /// (not the observers' gain estimates); not added again in total().
  double policy = 0;
  double total() const { return worlds + decide + env_step + observers; }
  RolloutTimes& operator+=(const RolloutTimes& o) {
    worlds += o.worlds, decide += o.decide, env_step += o.env_step, observers += o.observers, policy += o.policy;
    return *this;
  }
};

/// decide_in_turn: where the batch rows `waiting` (int64 [R], world · K + robot) are among a step's deciding rows
/// `rows`, as positions into `rows` (int64 [R]); m2as::Error when one of them did not decide (a robot that went on
/// must). What an observer that completes a transition with its robot's next decision state needs.
torch::Tensor decision_positions(const envs::PerceivedEnv& env, const torch::Tensor& rows,
                                 const torch::Tensor& waiting);

/// One joint decision of `policy` for every robot of `env` that decides now (RobotBatch::active), its inputs computed
/// as play() computes them (what its needs() ask; the robots in turn with decide_in_turn): int64 [E·K], NOP (I) for
/// every other row. For a caller that steps the environment itself (the Python module's baselines).
torch::Tensor decide(envs::PerceivedEnv& env, agents::Policy& policy);
/// Resets world e to seeds[e] (one seed per world of `env`) and plays until no robot of the
/// first `used` worlds decides (the other worlds are reset but never act). At each step the
/// rollout computes what the policy's needs() and the observers' needs() ask, calls the policy on
/// the deciding rows, applies the joint action (NOP for every other row) and calls the observers.
/// With `times`, the wall time of each part is added to it.
void play(envs::PerceivedEnv& env, agents::Policy& policy, const std::vector<uint64_t>& seeds, int used,
          const std::vector<RolloutObserver*>& observers, RolloutTimes* times = nullptr);

/// Plays `episodes` episodes on the seeds first_seed, first_seed + 1, … in chunks of env's E
/// worlds (the last chunk's spare worlds repeat its last seed and do not play).
void play_episodes(envs::PerceivedEnv& env, agents::Policy& policy, int64_t episodes, uint64_t first_seed,
                   const std::vector<RolloutObserver*>& observers, RolloutTimes* times = nullptr);

}  // namespace m2as::trainers
