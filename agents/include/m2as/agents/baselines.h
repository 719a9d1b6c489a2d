// The baseline policies of SPEC §7, behind the Policy interface. They read, besides the state,
// what the perceived environment tells about each candidate (PolicyInput's optional fields):
// its visit bits (nearest), its privileged expected information gain (oracle) and the one
// its belief gives (greedy).
#pragma once

#include "m2as/agents/policy.h"

namespace m2as::agents {

/// `nearest`: each robot drives to its nearest candidate that no robot has observed yet (visit
/// bits 0); NOP when there is none. The cheap end: every PoI is seen about once.
class NearestPolicy : public Policy {
 public:
  torch::Tensor act(const PolicyInput& input) override;
  std::string name() const override { return "nearest"; }
};

/// `sweep`: every robot visits every PoI, nearest first (always candidate 1 while one is
/// left). The upper bound on information, and the most expensive.
class SweepPolicy : public Policy {
 public:
  torch::Tensor act(const PolicyInput& input) override;
  std::string name() const override { return "sweep"; }
};

/// `clairvoyant`: knows every PoI's class (privileged) and takes only the observations a
/// smallest identifying set of modalities of that class needs (PolicyInput::candidate_needed),
/// nearest first; NOP when none is left. Full information at the least number of observations:
/// a lower bound on the travel of any policy as accurate as `sweep`.
class ClairvoyantPolicy : public Policy {
 public:
  torch::Tensor act(const PolicyInput& input) override;
  std::string name() const override { return "clairvoyant"; }
};

/// `oracle`: one-step look-ahead with privileged simulation: the candidate with the largest
/// expected gain (PolicyInput::expected_gain), or with the largest gain − λ_d · D when the
/// travel cost λ_d is on; NOP when no candidate's expected gain exceeds `threshold`.
class OraclePolicy : public Policy {
 public:
  explicit OraclePolicy(double threshold, double travel_cost = 0.0)
      : threshold_(threshold), travel_cost_(travel_cost) {}
  torch::Tensor act(const PolicyInput& input) override;
  std::string name() const override { return "oracle"; }
  /// Whether act() needs PolicyInput::expected_gain.
  static constexpr bool kNeedsGains = true;

 protected:
  OraclePolicy(double threshold, double travel_cost, bool on_belief)
      : threshold_(threshold), travel_cost_(travel_cost), on_belief_(on_belief) {}

 private:
  double threshold_, travel_cost_;
  bool on_belief_ = false;
};

/// `greedy`: the oracle's one-step look-ahead on the agent's own belief instead of the
/// simulator (PolicyInput::belief_gain): the best myopic policy that sees only the perceived
/// environment. The evaluation gives it its own draws of the estimate, so its
/// most-informative-action accuracy is what a 16-draw estimate of the gains scores against another.
class GreedyPolicy : public OraclePolicy {
 public:
  explicit GreedyPolicy(double threshold, double travel_cost = 0.0) : OraclePolicy(threshold, travel_cost, true) {}
  std::string name() const override { return "greedy"; }
};

}  // namespace m2as::agents
