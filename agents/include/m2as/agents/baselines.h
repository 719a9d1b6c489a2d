// The baseline policies of SPEC §7, behind the Policy interface. They read, besides the state,
// what the perceived environment tells about each candidate (PolicyInput's optional fields):
// its visit bits (nearest) and its privileged expected information gain (oracle).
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

 private:
  double threshold_, travel_cost_;
};

}  // namespace m2as::agents
