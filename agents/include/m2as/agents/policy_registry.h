// The one registry of policies by name (docs/design.md#baselines): what the command line offers
// and validates, what evaluation and rendering make. What a policy needs from the environment is
// its own needs(), not something the caller decides from its name.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "m2as/agents/policy.h"
#include "m2as/torch_modules/multi_head_dqn.h"

namespace m2as::agents {

/// What the registry's factories may use. Example:
/// `PolicyContext().network(agent.online()).seed(cfg.seed).threshold(0.1).travel_cost(0.7)`.
struct PolicyContext {
  /// The learnt network (`dqn`); empty for the baselines.
  TORCH_ARG(torch_modules::MultiHeadDQN, network) = nullptr;
  /// The run's seed: `random` draws from a generator seeded with seed + 17.
  TORCH_ARG(uint64_t, seed) = 1;
  /// Gain (nats) below which `oracle` and `greedy` take NOP.
  TORCH_ARG(double, threshold) = 0.1;
  /// λ_d of `oracle` and `greedy` (the environment's travel cost).
  TORCH_ARG(double, travel_cost) = 0.0;
  /// The environment's reward scale: `greedy_stop` stops when no scale · gain − λ_d · D is positive.
  TORCH_ARG(double, reward_scale) = 1.0;
  /// PoIs `lookahead` plans ahead (its routes have up to this many).
  TORCH_ARG(int, lookahead_depth) = 3;
};

/// Every registered name, in the order of evaluation tables: dqn, random, nearest, stop, sweep, tour,
/// oracle, greedy, greedy_stop, lookahead, clairvoyant.
const std::vector<std::string>& policy_names();
/// The names joined with ", " (for help texts and messages).
std::string policy_names_text();
/// The policy of that name; m2as::Error naming the known ones for any other, or for `dqn`
/// without a network.
std::unique_ptr<Policy> make_policy(const std::string& name, const PolicyContext& context);

}  // namespace m2as::agents
