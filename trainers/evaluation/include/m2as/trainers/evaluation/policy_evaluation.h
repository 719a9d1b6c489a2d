// The evaluation of a policy on the perceived environment (docs/design.md#metrics): fixed seeds
// never used in training, PoI classification accuracy and calibration of the final class beliefs,
// path length, observations, team return and the most-informative-action accuracy, measured by
// rollout observers.
#pragma once

#include <torch/arg.h>

#include <cstdint>
#include <string>
#include <vector>

#include "m2as/agents/policy.h"
#include "m2as/data/dataset.h"
#include "m2as/envs/perceived/perceived_env.h"
#include "m2as/torch_modules/naive_bayes.h"
#include "m2as/trainers/evaluation/episode_seeds.h"
#include "m2as/trainers/evaluation/rollout.h"
#include "m2as/trainers/evaluation/statistics.h"

namespace m2as::trainers {

/// Example: `EvaluationOptions().episodes(200).seed(kFirstEvaluationSeed)`.
struct EvaluationOptions {
  /// Episodes per policy.
  TORCH_ARG(int64_t, episodes) = 200;
  /// Seed of the first episode (from kFirstEvaluationSeed on: never used in training).
  TORCH_ARG(uint64_t, seed) = kFirstEvaluationSeed;
  /// Worlds played side by side.
  TORCH_ARG(int, num_envs) = 20;
  /// A decision is most informative when its chosen candidate's expected gain is at least this
  /// fraction of the best one's …
  TORCH_ARG(double, mia_ratio) = 0.95;
  /// … and NOP is right when no candidate's expected gain exceeds this (nats).
  TORCH_ARG(double, mia_threshold) = 0.1;
  /// Also score the decisions by the privileged gains (PolicyEvaluation::mia_privileged; NaN
  /// without). Training's periodic evaluation leaves them out: they are most of its time.
  TORCH_ARG(bool, privileged_gains) = true;
  /// Points of the lattice rule (a Fibonacci number; 2-D latent spaces) of the belief gains that
  /// decisions are judged by (docs/design.md#metrics); 0: the environment's `oracle_samples` random draws.
  TORCH_ARG(int, gain_lattice) = 144;
  /// Also measure the estimator's precision (PolicyEvaluation::mia_ceiling): a second estimate of
  /// the same size (another lattice shift, or other draws) costs as much again.
  TORCH_ARG(bool, gain_check) = true;
  /// Judge the decisions at all (the most-informative-action figures); without, only the
  /// episodes' outcomes are measured and the decision figures are NaN (training's baseline lines).
  TORCH_ARG(bool, decision_metrics) = true;
  /// PoIs the `lookahead` baseline plans ahead (agents::LookaheadPolicy).
  TORCH_ARG(int, lookahead_depth) = 3;
};

/// One evaluated episode: its seed and outcome.
struct EpisodeOutcome {
  uint64_t seed = 0;
  /// Share of PoIs whose final class belief's arg max is their class (the joint classifier on the
  /// final embeddings without a belief).
  double accuracy = 0;
  double path_length = 0, observations = 0, team_return = 0;
  /// PoIs classified right at the end, of how many.
  int64_t correct = 0, objects = 0;
  /// The joint classifier's share on the final embeddings (docs/design.md#metrics).
  double joint_accuracy = 0;
  /// Per PoI, means over the world's PoIs: −log b(true class), Σ_c (b(c) − [c = true])², and the
  /// class information its observations added up to (nats; at most H(C) in expectation).
  double log_loss = 0, brier = 0, class_information = 0;
  /// Per class of the world's table: the observations of its PoIs (each modality observes a PoI at most once) and
  /// how many PoIs it had (docs/design.md#distractor: what a team spends on a class it cannot learn more about).
  std::vector<int64_t> observations_by_class, pois_by_class;
};

/// The reliability diagram of the final class beliefs: PoIs binned by confidence (the arg max's
/// belief) into equal bins of [0, 1], each bin's count, mean confidence and share right (NaN for
/// an empty bin).
struct Calibration {
  std::vector<int64_t> count;
  std::vector<double> confidence, accuracy;
  /// Expected calibration error: Σ_b n_b / n · |accuracy_b − confidence_b|.
  double ece = 0;
};

/// What one world's final class beliefs score against the true classes (docs/design.md#metrics).
struct BeliefScores {
  int64_t correct = 0;             ///< PoIs whose arg max is their class
  double log_loss = 0, brier = 0;  ///< sums over the PoIs of −log b(c*) and Σ_c (b(c) − [c = c*])²
  std::vector<double> confidence;  ///< per PoI: max_c b(c)
  std::vector<bool> right;         ///< per PoI: the arg max is its class
};
/// Scores log beliefs [N, C] (each row normalised) against `truth` (N classes in [0, C); m2as::Error otherwise).
BeliefScores score_beliefs(const torch::Tensor& log_belief, const std::vector<int64_t>& truth);
/// The reliability diagram and ECE of (confidence, right) pairs in `bins` equal bins of [0, 1].
Calibration calibration_of(const std::vector<double>& confidence, const std::vector<bool>& right, int bins = 10);

/// The metrics of docs/design.md#metrics for one policy.
struct PolicyEvaluation {
  std::string policy;
  int64_t episodes = 0;
  Stat accuracy, path_length, observations, team_return;
  Stat joint_accuracy, log_loss, brier, class_information;
  Calibration calibration;
  /// Per class: observations per PoI of that class over every episode (pooled; NaN for a class no episode had).
  std::vector<double> observations_per_poi;
  /// Fraction of decisions that were most informative by the expected gains under the agent's
  /// belief (the headline figure), and by the privileged gains (a reference no policy that sees
  /// only its state can reach; NaN when not estimated), and how many decisions there were.
  double mia_accuracy = 0, mia_privileged = 0;
  /// The same with the run's own reward: a candidate's value is scale · gain − λ_d · D, NOP's 0.
  double mia_reward = 0;
  /// The estimator's precision: the share of these decisions where acting greedily on the second
  /// estimate (EvaluationOptions::gain_check) is most informative by the first, for the gain and
  /// the reward variant. A figure near it cannot be told from perfect; NaN when not measured.
  double mia_ceiling = 0, mia_reward_ceiling = 0;
  int64_t decisions = 0;
  /// Compute per decision, milliseconds: the policy's own inputs (the gain estimates, routes it
  /// asks for) and its act(), over its decisions (RolloutTimes::policy). A wall time: in
  /// evaluation.md, not in evaluation.json, whose numbers depend only on the seeds.
  double decision_ms = 0;
  /// Every episode, in the order they ended (by seed within a batch of worlds).
  std::vector<EpisodeOutcome> outcomes;
};

/// Observer: the metrics of the episodes it sees (classification by the final class beliefs, and
/// by the joint `classifier` on the final embeddings).
class EvaluationMetrics : public RolloutObserver {
 public:
  EvaluationMetrics(std::string policy, const torch_modules::GaussianNaiveBayes& classifier,
                    const EvaluationOptions& options)
      : classifier_(classifier), options_(options) {
    result_.policy = std::move(policy);
  }
  ObserverNeeds needs() const override {
    ObserverNeeds n;
    if (!options_.decision_metrics()) return n;
    n.belief_gains = true;
    n.privileged_gains = options_.privileged_gains();
    n.belief_lattice = options_.gain_lattice();
    n.belief_check = options_.gain_check();
    n.candidates = true;
    return n;
  }
  void on_reset(const envs::PerceivedEnv& env, int used) override;
  void on_step(const envs::PerceivedEnv& env, const RolloutStep& step) override;
  void on_end(const envs::PerceivedEnv& env, int used) override;
  /// The metrics so far.
  PolicyEvaluation result() const;

 private:
  const torch_modules::GaussianNaiveBayes& classifier_;
  EvaluationOptions options_;
  PolicyEvaluation result_;
  std::vector<EpisodeOutcome> outcomes_;
  std::vector<double> information_;  // per world of the current batch: class information so far
  std::vector<double> confidence_;   // per PoI of every episode: max_c b(c) …
  std::vector<bool> right_poi_;      // … and whether its arg max is its class
  int64_t right_ = 0, right_privileged_ = 0, right_reward_ = 0, right_ceiling_ = 0, right_reward_ceiling_ = 0;
};

/// Observer: every decision as a row of a data set in the stored form (data/dataset.h):
/// `state`, `modality`, `mask`, `expected_gain` (belief, the evaluator's estimate),
/// `expected_gain_check` (its second estimate), `expected_gain_privileged`, `distance` and the
/// chosen action as `label`.
class DecisionRecorder : public RolloutObserver {
 public:
  ObserverNeeds needs() const override {
    ObserverNeeds n;
    n.belief_gains = n.privileged_gains = n.belief_check = n.candidates = true;
    return n;
  }
  void on_step(const envs::PerceivedEnv& env, const RolloutStep& step) override;
  data::Dataset dataset() const;

 private:
  std::vector<torch::Tensor> state_, modality_, mask_, gain_, check_, privileged_, distance_, action_;
};

/// Plays `options.episodes` greedy episodes of `policy` on seeds options.seed, +1, … in `env`'s
/// worlds and measures them; `extra` observers (e.g. a DecisionRecorder) see the same steps.
PolicyEvaluation evaluate_policy(envs::PerceivedEnv& env, agents::Policy& policy,
                                 const torch_modules::GaussianNaiveBayes& classifier, const EvaluationOptions& options,
                                 const std::vector<RolloutObserver*>& extra = {});

}  // namespace m2as::trainers
