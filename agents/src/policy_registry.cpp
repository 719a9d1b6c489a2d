// The registry of policies by name (docs/design.md#baselines).
#include "m2as/agents/policy_registry.h"

#include <fmt/format.h>

#include <functional>
#include <utility>

#include "m2as/agents/baselines.h"
#include "m2as/core/error.h"

namespace m2as::agents {
namespace {

using Factory = std::function<std::unique_ptr<Policy>(const PolicyContext&)>;

const std::vector<std::pair<std::string, Factory>>& registry() {
  static const std::vector<std::pair<std::string, Factory>> r{
      {"dqn",
       [](const PolicyContext& c) -> std::unique_ptr<Policy> {
         if (c.network().is_empty()) throw Error("policy 'dqn' needs a trained network (a checkpoint of `m2as train`)");
         return std::make_unique<DQNPolicy>(c.network());
       }},
      {"random", [](const PolicyContext& c) { return std::make_unique<RandomPolicy>(c.seed() + 17); }},
      {"nearest", [](const PolicyContext&) { return std::make_unique<NearestPolicy>(); }},
      {"stop", [](const PolicyContext&) { return std::make_unique<StopPolicy>(); }},
      {"sweep", [](const PolicyContext&) { return std::make_unique<SweepPolicy>(); }},
      {"tour", [](const PolicyContext&) { return std::make_unique<TourPolicy>(); }},
      {"oracle", [](const PolicyContext& c) { return std::make_unique<OraclePolicy>(c.threshold(), c.travel_cost()); }},
      {"greedy", [](const PolicyContext& c) { return std::make_unique<GreedyPolicy>(c.threshold(), c.travel_cost()); }},
      {"greedy_stop",
       [](const PolicyContext& c) {
         return std::make_unique<GreedyPolicy>(OraclePolicy::paying(c.reward_scale(), c.travel_cost()));
       }},
      {"lookahead",
       [](const PolicyContext& c) {
         return std::make_unique<LookaheadPolicy>(c.lookahead_depth(), c.reward_scale(), c.travel_cost());
       }},
      {"clairvoyant", [](const PolicyContext&) { return std::make_unique<ClairvoyantPolicy>(); }},
  };
  return r;
}

}  // namespace

const std::vector<std::string>& policy_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const auto& [name, _] : registry()) n.push_back(name);
    return n;
  }();
  return names;
}

std::string policy_names_text() { return fmt::format("{}", fmt::join(policy_names(), ", ")); }

std::unique_ptr<Policy> make_policy(const std::string& name, const PolicyContext& context) {
  for (const auto& [n, factory] : registry())
    if (n == name) return factory(context);
  throw Error(fmt::format("unknown policy '{}' (known: {})", name, policy_names_text()));
}

}  // namespace m2as::agents
