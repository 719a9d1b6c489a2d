// What an evaluation leaves for its reader (docs/design.md#metrics): the Markdown table, the JSON
// and the per-episode CSV of `m2as evaluate`, and the excess-travel figure they share with the
// experiment report.
#pragma once

#include <nlohmann/json.hpp>

#include <optional>
#include <string>
#include <vector>

#include "m2as/trainers/evaluation/policy_evaluation.h"

namespace m2as::trainers {

/// The files of an evaluation folder (what `m2as evaluate` writes and `m2as experiment` reads).
inline constexpr const char* kEvaluationJson = "evaluation.json";
inline constexpr const char* kEvaluationTable = "evaluation.md";
inline constexpr const char* kEvaluationEpisodes = "evaluation_episodes.csv";

/// Excess travel of a path (docs/design.md#metrics): (path − clairvoyant's) / (sweep's −
/// clairvoyant's), so `sweep` (everything observed) is 1 and `clairvoyant` (the classes known) 0;
/// nullopt when the two paths are equal.
std::optional<double> excess_travel(double path, double sweep_path, double clairvoyant_path);

/// excess_travel of `r` among `results`; nullopt unless they hold `sweep` and `clairvoyant`.
std::optional<double> excess_travel(const std::vector<PolicyEvaluation>& results, const PolicyEvaluation& r);

/// The per-episode rows of evaluations as CSV: policy,episode,seed,team_return,accuracy,
/// correct,objects,path_length,observations (one row per episode; their means are the JSON's).
std::string evaluation_episodes_csv(const std::vector<PolicyEvaluation>& results);

/// Markdown table of evaluations.
std::string evaluation_table(const std::vector<PolicyEvaluation>& results);

/// {"policies": {name: {episodes, accuracy: {mean, sd}, …}}, "evaluation_seed", "mia_ratio",
/// "mia_threshold", "oracle_samples"}.
nlohmann::json evaluation_json(const std::vector<PolicyEvaluation>& results, const EvaluationOptions& options,
                               int oracle_samples);

}  // namespace m2as::trainers
