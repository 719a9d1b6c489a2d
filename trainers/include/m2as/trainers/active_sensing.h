// `m2as train` and `m2as evaluate`: the multi-headed DQN meta-agent (SPEC §6) learning active
// sensing on the perceived environment (SPEC §5), and the evaluation of SPEC §7 against the
// baselines on fixed seeds never used in training.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "m2as/agents/dqn_agent.h"
#include "m2as/agents/policy.h"
#include "m2as/agents/replay.h"
#include "m2as/envs/perceived_env.h"
#include "m2as/trainers/config.h"
#include "m2as/trainers/evaluation.h"

namespace m2as::trainers {

/// Everything `m2as train` reads from configs/active_sensing.yaml.
struct RLConfig {
  uint64_t seed = 1;
  int threads = 1;
  /// Worlds stepped side by side during training.
  int num_envs = 16;
  envs::PerceivedEnvOptions env;
  /// Network and agent settings (the network's sizes are filled in from the environment).
  std::vector<int64_t> trunk_hidden{128, 128}, head_hidden{64};
  double gamma = 0.95, lr = 1e-3, tau = 0.005, huber_delta = 1.0, grad_clip_norm = 10.0;
  int64_t batch_size = 64, target_update_every = 500;
  bool double_dqn = true;
  std::string target_update = "hard";
  double epsilon_start = 1.0, epsilon_end = 0.01;
  int64_t epsilon_steps = 20000;
  std::string epsilon_decay = "linear";
  int64_t replay_capacity = 100000;
  bool prioritized = false;
  double per_alpha = 0.6, per_beta_start = 0.4, per_beta_end = 1.0;
  int64_t n_step = 1;
  /// Training runs in rounds: every world plays one episode (seeds never used for evaluation).
  int64_t rounds = 200;
  int64_t learning_starts = 1000;
  int64_t updates_per_step = 1;
  /// Extra copies of every 1-step transition with its candidate slots reordered (augmentation;
  /// 0: none). Not combined with n-step returns.
  int64_t slot_permutations = 0;
  /// Quick greedy evaluation every so many rounds (on `eval_episodes` fixed seeds).
  int64_t eval_every = 20, eval_episodes = 32;
  int64_t checkpoint_every = 10;
  /// The evaluation of `m2as evaluate` (and the end of `m2as train`).
  int64_t evaluate_episodes = 200;
  uint64_t evaluate_seed = 1000000000ull;
  int evaluate_envs = 20;
  /// A decision is most informative when its expected gain is >= ratio × the best one's; NOP
  /// is when no candidate's expected gain exceeds the threshold (nats).
  double mia_ratio = 0.95, mia_threshold = 0.1;
  std::string resolved_yaml;
};

RLConfig read_rl_config(Config& config);

/// Agent options for an environment of these sizes.
agents::DQNAgentOptions make_agent_options(const RLConfig& config, int64_t state_dim, int64_t num_actions,
                                           int64_t num_heads);

/// Mean and standard deviation over episodes.
struct Stat {
  double mean = 0, sd = 0;
};

/// The metrics of SPEC §7 for one policy.
struct PolicyEvaluation {
  std::string policy;
  int64_t episodes = 0;
  Stat accuracy, path_length, observations, team_return;
  /// Fraction of decisions that were most informative by the expected gains under the agent's
  /// belief (GainEstimate::belief, the headline figure), and by the privileged gains (what the
  /// oracle knows: an upper bound no policy that sees only its state can reach), and how many
  /// decisions there were.
  double mia_accuracy = 0, mia_privileged = 0;
  int64_t decisions = 0;
};

struct EvaluationOptions {
  int64_t episodes = 200;
  uint64_t seed = 1000000000ull;
  double mia_ratio = 0.95, mia_threshold = 0.1;
  /// Compute expected gains at every decision (needed for the MIA accuracy and the oracle).
  bool with_gains = true;
};

/// Plays `episodes` greedy episodes of `policy` on seeds seed, seed + 1, … in `env`'s worlds
/// side by side and measures them. PoI classification: `classifier` on the final embeddings.
/// When `decisions` is given, every decision's state, modality, mask, expected gains and chosen
/// action are appended to it (as rows of tensors).
PolicyEvaluation evaluate_policy(envs::PerceivedEnv& env, agents::Policy& policy,
                                 const GaussianNaiveBayes& classifier, const EvaluationOptions& options,
                                 std::map<std::string, std::vector<torch::Tensor>>* decisions = nullptr);

/// Per decision (bool [B]): most informative? gains [B, I] (−1 padding), actions [B] (I =
/// NOP). When the best gain exceeds `threshold`, right means a candidate whose gain is at
/// least `ratio` × the best; otherwise only NOP is right.
torch::Tensor most_informative(const torch::Tensor& gains, const torch::Tensor& actions, int64_t I, double ratio,
                               double threshold);

/// The input a policy gets from the environment's current batch for the rows `rows`.
agents::PolicyInput policy_input(const envs::RobotBatch& batch, const torch::Tensor& rows,
                                 const torch::Tensor& gains = {}, const torch::Tensor& belief_gains = {});

/// Trains into `out_dir`: metrics.csv, plots, checkpoint.pt (agent, replay, VAE, classifier,
/// round, config; tmp + rename), policy.pt (TorchScript), evaluation.json/.md at the end.
/// `--resume` continues from the checkpoint with the same numbers as an uninterrupted run.
void run_train(const RLConfig& config, const std::string& vae_checkpoint, const std::string& out_dir,
               bool resume);

/// `m2as evaluate`: the named policies (dqn, random, nearest, sweep, oracle, greedy) on the checkpoint's
/// evaluation seeds; writes DIR/evaluation.json and DIR/evaluation.md and returns the table.
std::string run_evaluate(const std::string& checkpoint, const std::vector<std::string>& policies,
                         int64_t episodes, const std::string& out_dir, const std::string& decisions_out);

/// Markdown table of evaluations.
std::string evaluation_table(const std::vector<PolicyEvaluation>& results);

}  // namespace m2as::trainers
