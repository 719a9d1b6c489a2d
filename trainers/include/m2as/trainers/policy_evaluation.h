// The evaluation of a policy on the perceived environment (docs/design.md#metrics): fixed seeds
// never used in training, PoI classification accuracy, path length, observations, team return
// and the most-informative-action accuracy, as rollout observers; the table and JSON they make.
#pragma once

#include <torch/arg.h>
#include <nlohmann/json.hpp>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "m2as/agents/policy.h"
#include "m2as/data/dataset.h"
#include "m2as/envs/perceived/perceived_env.h"
#include "m2as/torch_modules/naive_bayes.h"
#include "m2as/trainers/rollout.h"

namespace m2as::trainers {

/// Example: `EvaluationOptions().episodes(200).seed(1000000000)`.
struct EvaluationOptions {
  /// Episodes per policy.
  TORCH_ARG(int64_t, episodes) = 200;
  /// Seed of the first episode (seeds from 10^9 on are never used in training).
  TORCH_ARG(uint64_t, seed) = 1000000000ull;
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
};

/// Mean, standard deviation (n − 1) and the half width of the 95 % confidence interval of the
/// mean (Student's t with n − 1 degrees of freedom: t · sd / √n; NaN for n < 2) over episodes.
struct Stat {
  double mean = 0, sd = 0, ci95 = 0;
};
Stat stat_of(const std::vector<double>& values);
/// {"mean", "sd", "ci95": [low, high]} (ci95 null for fewer than two episodes): how JSON files
/// give a Stat.
nlohmann::json stat_json(const Stat& s);
/// The 0.975 quantile of Student's t with `dof` degrees of freedom (exact to 3 decimals for
/// dof <= 30, a Cornish-Fisher expansion above; 1.96 in the limit).
double student_t975(int64_t dof);

/// One evaluated episode: its seed and outcome.
struct EpisodeOutcome {
  uint64_t seed = 0;
  double accuracy = 0, path_length = 0, observations = 0, team_return = 0;
  /// PoIs classified right at the end, of how many.
  int64_t correct = 0, objects = 0;
};

/// The metrics of docs/design.md#metrics for one policy.
struct PolicyEvaluation {
  std::string policy;
  int64_t episodes = 0;
  Stat accuracy, path_length, observations, team_return;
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
  /// Every episode, in the order they ended (by seed within a batch of worlds).
  std::vector<EpisodeOutcome> outcomes;
};

/// The decisions (int64 [B]) of acting greedily on `scores` [B, I] (−inf or < 0 padding, as in
/// most_informative): the best candidate, or NOP (= I) when no score exceeds `threshold`.
torch::Tensor greedy_decisions(const torch::Tensor& scores, int64_t I, double threshold);

/// The reward variant's scores: scale · gain − λ_d · distance, −inf where `gains` is padding (< 0).
torch::Tensor reward_scores(const torch::Tensor& gains, const torch::Tensor& distance, double scale,
                            double travel_cost);

/// Per decision (bool [B]): most informative? gains [B, I] (−1 padding), actions [B] (I =
/// NOP). When the best gain exceeds `threshold`, right means a candidate whose gain is at
/// least `ratio` × the best; otherwise only NOP is right.
torch::Tensor most_informative(const torch::Tensor& gains, const torch::Tensor& actions, int64_t I, double ratio,
                               double threshold);

/// Observer: the metrics of the episodes it sees (classification by `classifier` on the final
/// embeddings).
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
  void on_step(const envs::PerceivedEnv& env, const RolloutStep& step) override;
  void on_end(const envs::PerceivedEnv& env, int used) override;
  /// The metrics so far.
  PolicyEvaluation result() const;

 private:
  const torch_modules::GaussianNaiveBayes& classifier_;
  EvaluationOptions options_;
  PolicyEvaluation result_;
  std::vector<double> accuracy_, path_, observations_, return_;
  std::vector<EpisodeOutcome> outcomes_;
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

/// Excess travel of `r` (docs/design.md#metrics): (path − clairvoyant's) / (sweep's −
/// clairvoyant's), so `sweep` (everything observed) is 1 and `clairvoyant` (the classes known) 0;
/// nullopt unless `results` holds both policies with different path lengths.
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
