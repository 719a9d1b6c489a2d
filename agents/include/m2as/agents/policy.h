// The policy interface of docs/design.md#baselines: what every decision maker of the perceived
// environment implements, the learnt meta-agent (DQNPolicy) and the baselines (baselines.h).
// What a policy may see is a type: PolicyInput is the learnt policy's view (its state, head and
// mask); CandidateInfo is what the perceived environment knows about the candidates besides the
// state; PrivilegedInfo is what only the simulator knows, handed only to a policy whose needs()
// ask for it (oracle, clairvoyant).
#pragma once

#include <torch/torch.h>

#include <string>

#include "m2as/torch_modules/multi_head_dqn.h"

namespace m2as::agents {

/// What the learnt policy sees of one batch of decisions; row b is one robot in one world.
struct PolicyInput {
  torch::Tensor state;  ///< float [B, S]: the robot-specific policy state (docs/design.md#policy-state)
  torch::Tensor head;   ///< int64 [B]: the robot's modality, in [0, M)
  torch::Tensor mask;   ///< bool [B, A]: valid actions (a_1..a_I, NOP); at least one per row
};

/// What the perceived environment knows about each of the I candidates beyond the policy state
/// (no privileged look at the world). Fields are undefined unless the policy's needs() ask.
struct CandidateInfo {
  /// int64 [B, I]: visit bits of each candidate (bit m set when modality m has observed it).
  torch::Tensor visits;
  /// float [B, I]: each candidate's normalised path distance D (as in the state).
  torch::Tensor distance;
  /// float [B, I]: the expected information gain under the agent's own belief
  /// (docs/design.md#expected-gains), from the policy's own draws.
  torch::Tensor belief_gain;
  /// float [B, I]: the normalised length of the shortest route that starts with this candidate and
  /// then visits every other PoI the robot's modality has left (PerceivedEnv::tour_lengths).
  torch::Tensor tour;
  /// float [B, I, I]: entry (i, j) the normalised path distance from where the robot stops at
  /// candidate i (coming from where it is) to candidate j; 0 on the diagonal and for padding
  /// (PerceivedEnv::candidate_legs).
  torch::Tensor legs;
};

/// What only the simulator knows about each of the I candidates.
struct PrivilegedInfo {
  /// float [B, I]: the expected gain of observing the real object (the oracle's look-ahead).
  torch::Tensor expected_gain;
  /// bool [B, I]: the robot's modality is in the identifying set of the candidate's true class.
  torch::Tensor needed;
};

/// What a policy asks the rollout to compute for it at every decision.
struct PolicyNeeds {
  bool candidates = false;   ///< CandidateInfo::visits and ::distance
  bool belief_gain = false;  ///< CandidateInfo::belief_gain (costs a simulation per candidate)
  bool privileged = false;   ///< PrivilegedInfo (only baselines with a privileged look)
  bool tour = false;         ///< CandidateInfo::tour (a shortest-route search per candidate)
  bool legs = false;         ///< CandidateInfo::legs (I² path distances per robot)
};

/// One batch of decisions as a policy receives it. `privileged` is null unless needs().privileged.
struct Decision {
  PolicyInput input;
  CandidateInfo candidates;
  const PrivilegedInfo* privileged = nullptr;
};

/// A decision maker. act() returns int64 [B] actions, each valid under its row's mask.
/// Implementations may keep state (a generator), so act() is not const; they must not modify
/// the input.
class Policy {
 public:
  virtual ~Policy() = default;
  virtual torch::Tensor act(const Decision& decision) = 0;
  /// The name in evaluation tables and on the command line (`dqn`, `random`, …).
  virtual std::string name() const = 0;
  /// What the rollout must compute for act() besides the PolicyInput.
  virtual PolicyNeeds needs() const { return {}; }
};

/// m2as::Error unless state is float [B, S], head int64 [B], mask bool [B, A] and every row has
/// a valid action (`num_actions` > 0 also checks A).
void check_policy_input(const PolicyInput& input, int64_t num_actions = -1);

/// argmax over each row of `q` [B, A] with the invalid entries (mask false) set to −inf.
torch::Tensor masked_argmax(const torch::Tensor& q, const torch::Tensor& mask);

/// One action per row drawn uniformly among its valid ones (argmax of uniform keys).
torch::Tensor uniform_valid_actions(const torch::Tensor& mask, at::Generator gen);

/// `random`: uniform over the valid actions.
class RandomPolicy : public Policy {
 public:
  explicit RandomPolicy(uint64_t seed);
  torch::Tensor act(const Decision& decision) override;
  std::string name() const override { return "random"; }

 private:
  at::Generator gen_;
};

/// `dqn`: greedy over the valid actions of the network's Q-values (no exploration, no
/// autograd). It reads only the PolicyInput.
class DQNPolicy : public Policy {
 public:
  explicit DQNPolicy(torch_modules::MultiHeadDQN network);
  torch::Tensor act(const Decision& decision) override { return act(decision.input); }
  torch::Tensor act(const PolicyInput& input);
  std::string name() const override { return "dqn"; }

 private:
  torch_modules::MultiHeadDQN network_;
};

}  // namespace m2as::agents
