// What an evaluation leaves for its reader (docs/design.md#metrics): the Markdown table, the JSON
// and the per-episode CSV of `m2as evaluate`, and the excess-travel figure they share with the
// experiment report.
#pragma once

#include <nlohmann/json.hpp>

#include <optional>
#include <string>
#include <vector>

#include "m2as/trainers/evaluation/policy_evaluation.h"
#include "m2as/trainers/evaluation/statistics.h"

namespace m2as::trainers {

/// The files of an evaluation folder (what `m2as evaluate` writes and `m2as experiment` reads).
inline constexpr const char* kEvaluationJson = "evaluation.json";
inline constexpr const char* kEvaluationTable = "evaluation.md";
inline constexpr const char* kEvaluationEpisodes = "evaluation_episodes.csv";
inline constexpr const char* kEvaluationCalibration = "calibration.png";

/// Excess travel of a path (docs/design.md#metrics): (path − clairvoyant's) / (sweep's −
/// clairvoyant's), so `sweep` (everything observed) is 1 and `clairvoyant` (the classes known) 0;
/// nullopt when the two paths are equal.
std::optional<double> excess_travel(double path, double sweep_path, double clairvoyant_path);

/// excess_travel of `r` among `results`; nullopt unless they hold `sweep` and `clairvoyant`.
std::optional<double> excess_travel(const std::vector<PolicyEvaluation>& results, const PolicyEvaluation& r);

/// The per-episode rows of evaluations as CSV: policy,episode,seed,team_return,accuracy,
/// correct,objects,path_length,observations,joint_accuracy,log_loss,brier,class_information (one
/// row per episode; their means are the JSON's).
std::string evaluation_episodes_csv(const std::vector<PolicyEvaluation>& results);

/// One policy against a reference on the same episodes: paired_bootstrap of reference − policy for
/// each metric of kPairedMetrics (docs/design.md#metrics).
struct PairedComparison {
  std::string reference, policy;
  std::vector<PairedDifference> differences;  ///< in the order of kPairedMetrics
};
/// The metrics a PairedComparison holds, as evaluation.json names them.
inline const std::vector<std::string> kPairedMetrics{"accuracy", "path_length", "observations", "team_return",
                                                     "log_loss"};

/// Every policy of `results` but `reference` against it; m2as::Error when `reference` is not among
/// them or two policies did not play the same episodes (seeds).
std::vector<PairedComparison> paired_comparisons(const std::vector<PolicyEvaluation>& results,
                                                 const std::string& reference, int resamples = 10000);
/// The rows of an evaluation_episodes.csv as evaluations holding only their outcomes, in the file's
/// order of policies (m2as::Error naming the file and line for a missing column or a bad number).
std::vector<PolicyEvaluation> read_evaluation_episodes(const std::string& path);
/// `reference` against every other policy over several runs (each run: its policies on the same
/// episodes; e.g. one per training seed and M²VAE): the paired differences of all runs' episodes
/// with the two-stage bootstrap, runs with replacement and then episodes within each drawn run
/// (paired_bootstrap's clusters), so the interval holds the spread between runs. A policy is
/// compared when every run has it; m2as::Error when a run lacks the reference or two of its
/// policies did not play the same episodes.
std::vector<PairedComparison> pooled_comparisons(const std::vector<std::vector<PolicyEvaluation>>& runs,
                                                 const std::string& reference, int resamples = 10000);
/// {"reference", "resamples", "policies": {name: {metric: {"mean", "ci95": [low, high], "shown"}}}}.
nlohmann::json paired_json(const std::vector<PairedComparison>& comparisons, int resamples = 10000);
/// One sentence per comparison: "dqn − greedy: accuracy +0.012 [+0.004, +0.020], path −6.20 m
/// [−7.90, −4.50], …; shown: …; not shown: …" (a difference whose interval holds 0 is not shown).
std::string paired_sentences(const std::vector<PairedComparison>& comparisons);

/// Markdown table of evaluations.
std::string evaluation_table(const std::vector<PolicyEvaluation>& results);
/// Markdown table of the final class beliefs: class information per PoI, log-loss, Brier score,
/// expected calibration error and the joint classifier's accuracy.
std::string calibration_table(const std::vector<PolicyEvaluation>& results);

/// {"policies": {name: {episodes, accuracy: {mean, sd}, …}}, "evaluation_seed", "mia_ratio",
/// "mia_threshold", "oracle_samples"}.
nlohmann::json evaluation_json(const std::vector<PolicyEvaluation>& results, const EvaluationOptions& options,
                               int oracle_samples);

}  // namespace m2as::trainers
