// What an active-sensing checkpoint holds, in one place: the resolved config (world,
// environment, agent), the frozen M²VAE (options and weights) and the naive-Bayes classifiers
// fit on its pretraining data (the joint one and one per modality, the class belief), so the file alone evaluates,
// exports and renders; the agent (online and target networks, Adam, counters, generator), the replay contents, and the
// round. Written to a temporary file and renamed.
#pragma once

#include <torch/arg.h>

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "m2as/agents/dqn_agent.h"
#include "m2as/agents/policy_registry.h"
#include "m2as/agents/replay.h"
#include "m2as/envs/perceived/perceived_env.h"
#include "m2as/torch_modules/m2vae.h"
#include "m2as/trainers/rl/rl_config.h"

namespace m2as::trainers {

/// A trained run: what a checkpoint holds, rebuilt (RLCheckpoint::restore), or what `m2as train`
/// saves.
struct TrainedRun {
  RLConfig config;
  torch_modules::M2VAE vae{nullptr};
  /// The joint classifier (on the joint encoder's means) and the class belief (one class
  /// likelihood per modality; undefined for checkpoints without one).
  torch_modules::GaussianNaiveBayes classifier;
  envs::ClassBelief belief;
  std::unique_ptr<agents::DQNAgent> agent;
  /// The ICM with its optimiser (curiosity.icm; null otherwise).
  std::unique_ptr<agents::Curiosity> curiosity;
  int64_t round = 0;
  /// E worlds of the run's perceived environment (its M²VAE and class belief).
  envs::PerceivedEnv make_env(int num_envs) const { return make_perceived_env(config, vae, belief, num_envs); }
  /// What the registry's policies are made with for this run (agents/policy_registry.h): its network (none without an
  /// agent), seed, NOP threshold, λ_d, reward scale and look-ahead depth.
  agents::PolicyContext policy_context() const {
    return agents::PolicyContext()
        .network(agent ? agent->online() : torch_modules::MultiHeadDQN(nullptr))
        .seed(config.seed)
        .threshold(config.evaluate.mia_threshold())
        .travel_cost(config.env.travel_cost())
        .reward_scale(config.env.reward_scale())
        .lookahead_depth(config.evaluate.lookahead_depth());
  }
};

/// What a checkpoint holds besides the run. Example: `RLCheckpointSave().round(12).replay(&replay)`.
struct RLCheckpointSave {
  using ReplayPointer = const agents::ReplayBuffer*;
  /// Rounds played.
  TORCH_ARG(int64_t, round) = 0;
  /// The replay's contents (the last checkpoint); checkpoint.best.pt holds none.
  TORCH_ARG(ReplayPointer, replay) = nullptr;
  /// What ranks r > 0 of a distributed run add (rank_part_bytes), in rank order.
  TORCH_ARG(std::vector<std::string>, rank_parts) = std::vector<std::string>{};
  /// Keep the checkpoint it replaces as checkpoint.previous.pt (trainers/run/checkpoint_file.h).
  TORCH_ARG(bool, keep_previous) = true;
};

/// Writes `run` (its resolved config, M²VAE, classifiers and agent) and `what` to `path`,
/// atomically.
void save_rl_checkpoint(const std::string& path, const TrainedRun& run, const RLCheckpointSave& what = {});

/// What rank r > 0 of a distributed run adds to the checkpoint (its replay and its agent's
/// generator; the networks are the same on every rank): the bytes that save_rl_checkpoint's
/// `rank_parts[r - 1]` takes and RLCheckpoint::restore_rank reads.
std::string rank_part_bytes(const agents::DQNAgent& agent, const agents::ReplayBuffer& replay,
                            const agents::Curiosity* curiosity = nullptr);

/// A checkpoint read back; every failure is an m2as::Error naming the file.
class RLCheckpoint {
 public:
  static RLCheckpoint read(const std::string& path);
  /// The same from the file's bytes (broadcast by a distributed run's main rank); `name` is the
  /// file the messages name.
  static RLCheckpoint from_bytes(std::string bytes, const std::string& name);
  /// Processes of the run that wrote it (1 for single-process runs).
  int64_t world_size() const { return world_size_; }
  /// Rank `rank`'s own part: rank 0's replay, or the replay and generator rank r > 0 added.
  void restore_rank(int rank, agents::DQNAgent& agent, agents::ReplayBuffer& replay,
                    agents::Curiosity* curiosity = nullptr) const;
  const std::string& config_yaml() const { return config_yaml_; }
  int64_t round() const { return round_; }
  const std::string& path() const { return path_; }
  torch_modules::M2VAE make_vae() const;
  torch_modules::GaussianNaiveBayes classifier() const;
  /// The class belief (envs::ClassBelief); undefined for checkpoints without one. A checkpoint
  /// of the per-subset form before it gives its single-modality classifiers.
  envs::ClassBelief class_belief() const;
  /// m2as::Error naming the sizes when the stored agent does not fit `agent`'s architecture.
  void restore_agent(agents::DQNAgent& agent) const;
  /// The ICM and its optimiser; m2as::Error when the checkpoint holds none or one of other sizes.
  void restore_curiosity(agents::Curiosity& curiosity) const;
  void restore_replay(agents::ReplayBuffer& replay) const;
  bool has_replay() const { return has_replay_; }
  /// The run rebuilt: its config (read and checked again), M²VAE, classifiers and agent. The
  /// restore() calls are the one place where an agent is made from a checkpoint (evaluate,
  /// export, render, resume).
  TrainedRun restore() const;
  /// The same with `config` in place of the stored one (a --resume's, which may differ from it in
  /// the resume keys only): m2as::Error naming the sizes when the stored agent does not fit. Only this form
  /// restores the curiosity module (TrainedRun::curiosity), which training needs and an evaluation does not.
  TrainedRun restore(const RLConfig& config) const;
  /// The same with `--set key=value` overrides of the stored config, for evaluating where the run
  /// was not trained: only world.*, env.*, evaluate.*, seed and threads (m2as::Error naming any
  /// other key, and naming the keys when the trained network cannot serve the changed state).
  TrainedRun restore(const std::vector<std::string>& sets) const;

 private:
  TrainedRun restore(const RLConfig& config, const std::vector<std::string>& sets, bool curiosity) const;
  static RLCheckpoint load(const std::string& name,
                           const std::function<void(torch::serialize::InputArchive&)>& load_archive);
  std::string path_, config_yaml_, vae_options_;
  std::shared_ptr<torch::serialize::InputArchive> archive_;
  std::shared_ptr<const std::string> bytes_;  // from_bytes: what the archive was read from
  int64_t round_ = 0;
  int64_t world_size_ = 1;
  bool has_replay_ = false;
};

}  // namespace m2as::trainers
