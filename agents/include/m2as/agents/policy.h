// The policy interface of SPEC §7: what every decision maker of the perceived environment
// implements — the learnt meta-agent (DQNPolicy) and the baselines (`random` here; `nearest`,
// `sweep`, `oracle` next to the environment). The environment batches all robots that have to
// decide (over robots and environments) into one PolicyInput and applies the returned actions.
#pragma once

#include <torch/torch.h>

#include <string>

#include "m2as/torch_modules/multi_head_dqn.h"

namespace m2as::agents {

/// One batch of decisions: row b is one robot in one environment. `state`, `head` and `mask`
/// are always set (the DQN sees nothing else); the optional fields are what the perceived
/// environment can tell baselines about the I candidates (undefined when not provided; a
/// policy that needs one raises m2as::Error naming it).
struct PolicyInput {
  torch::Tensor state;  ///< float [B, S]: the robot-specific policy state (SPEC §5)
  torch::Tensor head;   ///< int64 [B]: the robot's modality, in [0, M)
  torch::Tensor mask;   ///< bool [B, A]: valid actions (a_1..a_I, NOP); at least one per row

  /// Optional, int64 [B, I]: visit bits of each candidate PoI (bit m set when modality m has
  /// observed it; 0 = no robot has seen it yet).
  torch::Tensor candidate_visits = {};
  /// Optional, float [B, I]: each candidate's path distance D (as in the state).
  torch::Tensor candidate_distance = {};
  /// Optional, float [B, I]: privileged expected information gain of observing each candidate
  /// (the oracle's look-ahead).
  torch::Tensor expected_gain = {};
  /// Optional, float [B, I]: the expected information gain under the agent's belief
  /// (GainEstimate::belief: simulated from the M²VAE's generative model, no privileged look).
  torch::Tensor belief_gain = {};
  /// Optional, privileged, bool [B, I]: the robot's modality is needed to identify the
  /// candidate's true class (RobotBatch::candidate_needed).
  torch::Tensor candidate_needed = {};
};

/// A decision maker. act() returns int64 [B] actions, each valid under its row's mask.
/// Implementations may keep state (a generator, the environment they look at), so act() is
/// not const; they must not modify the input.
class Policy {
 public:
  virtual ~Policy() = default;
  virtual torch::Tensor act(const PolicyInput& input) = 0;
  /// The name used in evaluation tables (`dqn`, `random`, …).
  virtual std::string name() const = 0;
};

/// m2as::Error unless state is float [B, S], head int64 [B], mask bool [B, A] and every row has
/// a valid action (`num_actions` > 0 also checks A).
void check_policy_input(const PolicyInput& input, int64_t num_actions = -1);

/// argmax over each row of `q` [B, A] with the invalid entries (mask false) set to −inf.
torch::Tensor masked_argmax(const torch::Tensor& q, const torch::Tensor& mask);

/// One action per row drawn uniformly among its valid ones (argmax of uniform keys).
torch::Tensor uniform_valid_actions(const torch::Tensor& mask, at::Generator gen);

/// `random` of SPEC §7: uniform over the valid actions.
class RandomPolicy : public Policy {
 public:
  explicit RandomPolicy(uint64_t seed);
  torch::Tensor act(const PolicyInput& input) override;
  std::string name() const override { return "random"; }

 private:
  at::Generator gen_;
};

/// `dqn` of SPEC §7: greedy over the valid actions of the network's Q-values (no exploration,
/// no autograd).
class DQNPolicy : public Policy {
 public:
  explicit DQNPolicy(MultiHeadDQN network);
  torch::Tensor act(const PolicyInput& input) override;
  std::string name() const override { return "dqn"; }

 private:
  MultiHeadDQN network_;
};

}  // namespace m2as::agents
