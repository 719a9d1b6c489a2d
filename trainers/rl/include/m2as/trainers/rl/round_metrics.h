// A training round as `m2as train` reports it (docs/design.md#dqn, #run-folders): its sums over
// one rank's worlds, reduced over the ranks field by field, and the row of metrics.csv (whose
// header comes from the same row) and the progress line they make.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "m2as/trainers/evaluation/policy_evaluation.h"
#include "m2as/trainers/evaluation/rollout.h"
#include "m2as/trainers/rl/learner.h"
#include "m2as/trainers/run/metrics_log.h"
#include "m2as/trainers/run/process_group.h"

namespace m2as::trainers {

/// What a round adds up to on one rank, summed over the ranks by reduce_round_totals.
struct RoundTotals {
  double team_return = 0, observations = 0, path_length = 0;  ///< over the rank's worlds
  double joint_steps = 0;                                     ///< steps × worlds
  double transitions = 0;                                     ///< stored by the rank so far
  /// Sums over the rank's updates of the round.
  double loss = 0, mean_q = 0, mean_abs_td = 0, reward_loss = 0, grad_norm = 0;
  double icm_loss = 0, icm_inverse_loss = 0, icm_forward_loss = 0, intrinsic_return = 0;

  /// Every field, in one list (what the reduction walks).
  template <class F>
  void for_each_field(F&& f) {
    for (double* field :
         {&team_return, &observations, &path_length, &joint_steps, &transitions, &loss, &mean_q, &mean_abs_td,
          &reward_loss, &grad_norm, &icm_loss, &icm_inverse_loss, &icm_forward_loss, &intrinsic_return})
      f(*field);
  }
};

/// This rank's totals of the round: its E worlds' episode statistics and `learning`'s sums.
RoundTotals round_totals(const envs::PerceivedEnv& env, const LearningSums& learning, int64_t transitions);

/// Every field summed over the ranks of `group` (in one small allreduce; unchanged in a single process).
RoundTotals reduce_round_totals(ProcessGroup& group, RoundTotals totals);

/// The means over the round's updates (all ranks'; each rank makes the same number of updates).
struct UpdateMeans {
  double loss = 0, reward_loss = 0, grad_norm = 0, mean_q = 0, mean_abs_td = 0;
  double icm_loss = 0, icm_inverse_loss = 0, icm_forward_loss = 0, intrinsic_return = 0;
};

/// The greedy evaluation of a round (train.eval_every).
struct RoundEvaluation {
  double team_return = 0, team_return_ci95 = 0, accuracy = 0, path_length = 0, observations = 0;
  double mia_accuracy = 0, mia_reward = 0;
  static RoundEvaluation of(const PolicyEvaluation& evaluation);
};

/// One row of train's metrics.csv (docs/run_folders.md#metrics-train).
struct RoundMetrics {
  int64_t round = 0, episodes = 0, transitions = 0, updates = 0;
  double epsilon = 0;
  /// The whole round, from the previous row to this one, and its parts.
  double seconds = 0;
  RolloutTimes times;
  double seconds_evaluation = 0;
  double steps_per_second = 0;
  /// Means per training episode of the round (exploring).
  double train_return = 0, train_observations = 0, train_path_length = 0;
  /// Rounds with updates only.
  std::optional<UpdateMeans> learning;
  /// Rounds with an evaluation only.
  std::optional<RoundEvaluation> evaluation;
  /// curiosity.icm: the ICM's columns (learning's icm_* and intrinsic_return, the probe's) are in the row.
  bool curiosity = false;
  std::optional<CuriosityProbe> probe;

  /// The round from the totals over every rank (`worlds` = W · E of them, `updates` of the
  /// round per rank, `world_size` ranks); the times and the evaluation are filled in after.
  static RoundMetrics of(const RoundTotals& all_ranks, int64_t round, int64_t worlds, int64_t updates, int world_size);

  /// The row: every column with its value, in the file's order (empty cells for what the round
  /// did not have). Its names are the header.
  CsvRow row() const;
  /// The header of train's metrics.csv (with the curiosity module's columns).
  static std::vector<std::string> header(bool curiosity = false);
  /// The progress line's fields: ε, the return, the evaluation's return, accuracy and
  /// most-informative share, the loss.
  std::vector<std::pair<std::string, double>> progress_fields() const;
};

}  // namespace m2as::trainers
