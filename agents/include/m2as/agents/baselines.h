// The baseline policies of docs/design.md#baselines, behind the Policy interface. Besides the
// state they read what their needs() ask the rollout for: the candidates' visit bits and
// distances (nearest, the travel cost of oracle and greedy), the belief gains (greedy) and the
// privileged look at the world (oracle, clairvoyant).
#pragma once

#include "m2as/agents/policy.h"

namespace m2as::agents {

/// `nearest`: each robot drives to its nearest candidate that no robot has observed yet (visit
/// bits 0); NOP when there is none. The cheap end: every PoI is seen about once.
class NearestPolicy : public Policy {
 public:
  torch::Tensor act(const Decision& decision) override;
  std::string name() const override { return "nearest"; }
  PolicyNeeds needs() const override { return {/*candidates=*/true}; }
};

/// `stop`: every robot stops at once (NOP): the PoIs are classified from the class prior alone. The floor of every
/// accuracy-path front (docs/design.md#fronts): the accuracy a team has at no travel.
class StopPolicy : public Policy {
 public:
  torch::Tensor act(const Decision& decision) override;
  std::string name() const override { return "stop"; }
};

/// `sweep`: every robot visits every PoI, nearest first (always candidate 1 while one is
/// left). The upper bound on information, and the most expensive.
class SweepPolicy : public Policy {
 public:
  torch::Tensor act(const Decision& decision) override;
  std::string name() const override { return "sweep"; }
};

/// `tour`: `sweep` on a shortest route. Every robot visits every PoI, taking the candidate that
/// starts the shortest route through all the PoIs its modality has left (CandidateInfo::tour,
/// planned again at every decision from where the robot is). A class-blind policy that needs only
/// the object positions: what a sweep's travel is when it is routed well.
class TourPolicy : public Policy {
 public:
  torch::Tensor act(const Decision& decision) override;
  std::string name() const override { return "tour"; }
  PolicyNeeds needs() const override {
    PolicyNeeds n;
    n.tour = true;
    return n;
  }
};

/// `clairvoyant`: knows every PoI's class (privileged) and takes only the observations a
/// smallest identifying set of modalities of that class needs (PrivilegedInfo::needed),
/// nearest first; NOP when none is left. Full information at the least number of observations:
/// a lower bound on the travel of any policy as accurate as `sweep`.
class ClairvoyantPolicy : public Policy {
 public:
  torch::Tensor act(const Decision& decision) override;
  std::string name() const override { return "clairvoyant"; }
  PolicyNeeds needs() const override { return {false, false, /*privileged=*/true}; }
};

/// `oracle`: one-step look-ahead with privileged simulation: the candidate with the largest
/// expected gain (PrivilegedInfo::expected_gain), or with the largest gain − λ_d · D when the
/// travel cost λ_d is on; NOP when no candidate's expected gain exceeds `threshold`.
class OraclePolicy : public Policy {
 public:
  explicit OraclePolicy(double threshold, double travel_cost = 0.0)
      : threshold_(threshold), travel_cost_(travel_cost) {}
  /// The stop-aware rule instead: the candidate with the largest reward scale · gain − λ_d · D,
  /// NOP when none is positive (nothing pays for the drive); `threshold` is not used.
  static OraclePolicy paying(double reward_scale, double travel_cost) {
    OraclePolicy p(0.0, travel_cost);
    p.paying_ = true, p.reward_scale_ = reward_scale;
    return p;
  }
  torch::Tensor act(const Decision& decision) override;
  std::string name() const override { return "oracle"; }
  PolicyNeeds needs() const override { return {travel_cost_ > 0, false, /*privileged=*/true}; }

 protected:
  /// The look-ahead rule on `gain` [B, I] (distances from the decision when λ_d > 0).
  torch::Tensor choose(const Decision& decision, const torch::Tensor& gain) const;
  bool paying() const { return paying_; }

 private:
  double threshold_, travel_cost_;
  bool paying_ = false;
  double reward_scale_ = 1.0;
};

/// `greedy`: the oracle's one-step look-ahead on the agent's own belief instead of the
/// simulator (CandidateInfo::belief_gain): the best myopic policy that sees only the perceived
/// environment. The rollout gives it draws of its own, so its most-informative-action accuracy
/// is what one estimate of the gains scores against another.
/// Built from OraclePolicy::paying it is `greedy_stop`: greedy that stops when no candidate's
/// expected reward is positive (measured weaker than `greedy`: a one-step stop is final and gives
/// up PoIs that pay only together; docs/active_sensing.md#default-pipeline).
class GreedyPolicy : public OraclePolicy {
 public:
  explicit GreedyPolicy(double threshold, double travel_cost = 0.0) : OraclePolicy(threshold, travel_cost) {}
  explicit GreedyPolicy(const OraclePolicy& rule) : OraclePolicy(rule) {}
  torch::Tensor act(const Decision& decision) override;
  std::string name() const override { return paying() ? "greedy_stop" : "greedy"; }
  PolicyNeeds needs() const override {
    return {OraclePolicy::needs().candidates || paying(), /*belief_gain=*/true, false};
  }
};

/// `lookahead`: a planner on the agent's own belief model, `greedy_stop` looking `depth` PoIs
/// ahead. Each robot scores every route of up to `depth` of its candidates (in any order) by
/// Σ_t (scale · ĝ_t − λ_d · D_t): ĝ the expected gains under the perceived environment's own
/// generative model (CandidateInfo::belief_gain, exact for one robot: observing one PoI does not
/// change another's belief), D_1 the distance to the first, D_t the leg between consecutive ones
/// (CandidateInfo::legs, each from where the robot stops at the PoI before when it comes from
/// where it is). It drives to the first PoI of the best route, NOP when no route pays (value ≤ 0),
/// and plans again at the next decision (receding horizon). Depth 1 is `greedy_stop`. The robots
/// plan alone: a teammate's observation of the same PoI in the same step is not foreseen.
class LookaheadPolicy : public Policy {
 public:
  LookaheadPolicy(int depth, double reward_scale, double travel_cost);
  torch::Tensor act(const Decision& decision) override;
  std::string name() const override { return "lookahead"; }
  PolicyNeeds needs() const override {
    PolicyNeeds n;
    n.candidates = n.belief_gain = n.legs = true;
    return n;
  }
  int depth() const { return depth_; }

 private:
  int depth_;
  double reward_scale_, travel_cost_;
};

}  // namespace m2as::agents
