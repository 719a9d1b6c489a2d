// The evaluation's table, JSON and per-episode CSV (docs/design.md#metrics).
#include "m2as/trainers/evaluation/evaluation_report.h"

#include <fmt/format.h>

#include <cmath>

#include "m2as/trainers/evaluation/statistics.h"

namespace m2as::trainers {

std::optional<double> excess_travel(double path, double sweep_path, double clairvoyant_path) {
  const double span = sweep_path - clairvoyant_path;
  if (span == 0.0) return std::nullopt;
  return (path - clairvoyant_path) / span;
}

std::optional<double> excess_travel(const std::vector<PolicyEvaluation>& results, const PolicyEvaluation& r) {
  const PolicyEvaluation *sweep = nullptr, *clairvoyant = nullptr;
  for (const auto& e : results) {
    if (e.policy == "sweep") sweep = &e;
    if (e.policy == "clairvoyant") clairvoyant = &e;
  }
  if (!sweep || !clairvoyant) return std::nullopt;
  return excess_travel(r.path_length.mean, sweep->path_length.mean, clairvoyant->path_length.mean);
}

std::string evaluation_episodes_csv(const std::vector<PolicyEvaluation>& results) {
  std::string csv = "policy,episode,seed,team_return,accuracy,correct,objects,path_length,observations\n";
  for (const auto& r : results)
    for (size_t i = 0; i < r.outcomes.size(); ++i) {
      const auto& o = r.outcomes[i];
      csv += fmt::format("{},{},{},{},{},{},{},{},{}\n", r.policy, i + 1, o.seed, o.team_return, o.accuracy, o.correct,
                         o.objects, o.path_length, o.observations);
    }
  return csv;
}

std::string evaluation_table(const std::vector<PolicyEvaluation>& results) {
  std::string t =
      "| policy | PoI accuracy | path length (m) | excess travel | observations | team return | "
      "most-informative actions: gain | reward | (privileged gains) | estimator agreement: gain / reward | "
      "decisions |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|\n";
  auto share = [](double v) { return std::isnan(v) ? std::string("–") : fmt::format("{:.4f}", v); };
  for (const auto& r : results) {
    const auto excess = excess_travel(results, r);
    t += fmt::format(
        "| {} | {:.3f} ± {:.3f} | {:.2f} ± {:.2f} | {} | {:.2f} ± {:.2f} | {:.3f} ± {:.3f} | {} | {} | {} | {} / {} | "
        "{} |\n",
        r.policy, r.accuracy.mean, r.accuracy.sd, r.path_length.mean, r.path_length.sd,
        excess ? fmt::format("{:.3f}", *excess) : std::string("–"), r.observations.mean, r.observations.sd,
        r.team_return.mean, r.team_return.sd, share(r.mia_accuracy), share(r.mia_reward), share(r.mia_privileged),
        share(r.mia_ceiling), share(r.mia_reward_ceiling), r.decisions);
  }
  return t;
}

nlohmann::json evaluation_json(const std::vector<PolicyEvaluation>& results, const EvaluationOptions& o,
                               int oracle_samples) {
  const auto stat = stat_json;
  auto number = [](double v) { return std::isnan(v) ? nlohmann::json(nullptr) : nlohmann::json(v); };
  nlohmann::json j;
  j["policies"] = nlohmann::json::object();
  for (const auto& r : results) {
    const auto excess = excess_travel(results, r);
    j["policies"][r.policy] = {{"episodes", r.episodes},
                               {"accuracy", stat(r.accuracy)},
                               {"path_length", stat(r.path_length)},
                               {"observations", stat(r.observations)},
                               {"team_return", stat(r.team_return)},
                               {"most_informative_action_accuracy", r.mia_accuracy},
                               {"most_informative_action_accuracy_privileged", number(r.mia_privileged)},
                               {"most_informative_action_accuracy_reward", r.mia_reward},
                               {"estimator_agreement", number(r.mia_ceiling)},
                               {"estimator_agreement_reward", number(r.mia_reward_ceiling)},
                               {"decisions", r.decisions},
                               {"excess_travel", excess ? nlohmann::json(*excess) : nlohmann::json(nullptr)}};
  }
  j["evaluation_seed"] = o.seed();
  j["mia_ratio"] = o.mia_ratio();
  j["mia_threshold"] = o.mia_threshold();
  j["oracle_samples"] = oracle_samples;
  j["gain_lattice"] = o.gain_lattice();
  return j;
}

}  // namespace m2as::trainers
