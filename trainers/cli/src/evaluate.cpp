// `m2as evaluate`: a trained run against the baselines (docs/design.md#evaluation).
#include <fmt/format.h>

#include <algorithm>
#include <memory>
#include <sstream>

#include "commands.h"
#include "m2as/agents/policy_registry.h"
#include "m2as/trainers/cli/command.h"
#include "m2as/trainers/cli/options.h"
#include "m2as/trainers/evaluation/episode_seeds.h"
#include "m2as/trainers/rl/evaluate_run.h"

namespace m2as::trainers::cli {
namespace {

struct Options {
  std::string checkpoint, out, policies = fmt::format("{}", fmt::join(agents::policy_names(), ",")), decisions,
                               reference, split = "test";
  std::optional<int64_t> episodes, seed;
  std::optional<int> threads;
  std::vector<std::string> sets;

  std::vector<std::string> policy_list() const {
    std::vector<std::string> names;
    std::stringstream ss(policies);
    for (std::string p; std::getline(ss, p, ',');)
      if (!p.empty()) names.push_back(p);
    return names;
  }
};

// --policies names at least one policy, and only known ones.
std::string policies_error(const Options& o) {
  const auto names = o.policy_list();
  if (names.empty()) return "evaluate: --policies names no policy (of: " + agents::policy_names_text() + ")";
  for (const auto& n : names)
    if (std::find(agents::policy_names().begin(), agents::policy_names().end(), n) == agents::policy_names().end())
      return fmt::format("evaluate: --policies: unknown policy '{}' (known: {})", n, agents::policy_names_text());
  if (!o.reference.empty() && std::find(names.begin(), names.end(), o.reference) == names.end())
    return fmt::format("evaluate: --reference '{}' is not among --policies ({})", o.reference, o.policies);
  return "";
}

}  // namespace

Command evaluate_command() {
  return {
      "evaluate", "compare the learnt policy with the baselines (docs/design.md#evaluation)", [](CLI::App& app) {
        auto o = std::make_shared<Options>();
        app.add_option("--checkpoint", o->checkpoint, "checkpoint.pt (or checkpoint.best.pt) of `m2as train`")
            ->required();
        app.add_option("--policies", o->policies, "comma-separated, of: " + agents::policy_names_text());
        app.add_option("--episodes", o->episodes, "episodes per policy (default: the run's evaluate.episodes)")
            ->check(whole_number(1, 1000000));
        app.add_option("--split", o->split,
                       fmt::format("the block of episodes: test (seeds from {}, what results report) or validation "
                                   "(from {}, what training chose its best checkpoint on)",
                                   kFirstTestSeed, kFirstValidationSeed))
            ->check(CLI::IsMember(enum_choices<EvaluationSplit>()));
        app.add_option("--seed", o->seed, "seed of the first episode, instead of the first of --split's block")
            ->check(whole_number(0));
        app.add_option("--threads", o->threads, "LibTorch threads (default: the run's)")->check(thread_count());
        app.add_option("--out", o->out, "folder for evaluation.json, evaluation.md and evaluation_episodes.csv")
            ->required();
        app.add_option("--reference", o->reference,
                       "the policy every other one is compared with on the same episodes (default: dqn when "
                       "evaluated, else the first of --policies)");
        app.add_option("--decisions-out", o->decisions, "also write every DQN decision (stored data form) to this .pt");
        app.add_option("--set", o->sets,
                       "override a world.*, env.* or evaluate.* key of the run: --set world.map=maps/office.yaml");
        CommandAction a;
        a.usage_error = [o] { return policies_error(*o); };
        a.out_folder = [o] { return o->out; };
        a.run = [o] {
          std::vector<std::string> sets{
              fmt::format("evaluate.seed={}", first_seed(parse_enum<EvaluationSplit>(o->split, "evaluate: --split")))};
          sets.insert(sets.end(), o->sets.begin(), o->sets.end());
          if (o->seed) sets.push_back(fmt::format("evaluate.seed={}", *o->seed));
          if (o->threads) sets.push_back(fmt::format("threads={}", *o->threads));
          fmt::print("{}", run_evaluate(o->checkpoint, o->policy_list(), o->episodes.value_or(0), o->out, o->decisions,
                                        sets, o->reference));
        };
        return a;
      }};
}

}  // namespace m2as::trainers::cli
