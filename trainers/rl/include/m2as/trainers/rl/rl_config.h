// What `m2as train` reads from configs/active_sensing.yaml, mapped onto the library's own Options
// structs in this one place (docs/design.md#interfaces): an absent key keeps the Options' default,
// so every default has one home, and the resolved config a run writes shows every value used.
#pragma once

#include <torch/arg.h>

#include <cstdint>
#include <string>

#include "m2as/agents/curiosity.h"
#include "m2as/agents/dqn_agent.h"
#include "m2as/agents/replay.h"
#include "m2as/envs/perceived/perceived_env.h"
#include "m2as/trainers/evaluation/policy_evaluation.h"
#include "m2as/trainers/run/config.h"
#include "m2as/trainers/run/process_group.h"

namespace m2as::trainers {

/// The training loop of `m2as train` (docs/design.md#dqn): rounds in which every world plays one
/// episode. Example: `TrainOptions().rounds(50).updates_per_step(4)`.
struct TrainOptions {
  /// Rounds (each: one episode in each of the E worlds, seeds never used for evaluation).
  TORCH_ARG(int64_t, rounds) = 200;
  /// Stored transitions before the first update.
  TORCH_ARG(int64_t, learning_starts) = 1000;
  /// Gradient steps per joint step of the E worlds.
  TORCH_ARG(int64_t, updates_per_step) = 1;
  /// Extra copies of every 1-step transition with its candidate slots reordered
  /// (docs/design.md#replay; 0: none). Not combined with n-step returns.
  TORCH_ARG(int64_t, slot_permutations) = 0;
  /// A quick greedy evaluation every so many rounds, on `eval_episodes` evaluation seeds.
  TORCH_ARG(int64_t, eval_every) = 20;
  TORCH_ARG(int64_t, eval_episodes) = 32;
  /// Rounds between checkpoints (and always after the last).
  TORCH_ARG(int64_t, checkpoint_every) = 10;
};

/// What the curiosity module observes (docs/design.md#curiosity).
enum class CuriosityInput {
  /// The robot's policy state, the DQN's input (the M²VAE's embeddings, distances, …).
  kState,
  /// The raw reading the robot took last (zeros before its first; StepResult::readings): no M²VAE at all, the
  /// curiosity agent one would build without the perceived environment.
  kReadings,
};

/// What the robots learn from besides the perceived environment's reward (docs/design.md#curiosity): the ICM's
/// intrinsic reward and an extrinsic reward at the episode's end. Example:
/// `CuriosityConfig().icm(true).information(false)`.
struct CuriosityConfig {
  /// Add the ICM's intrinsic return to every sampled batch's rewards.
  TORCH_ARG(bool, icm) = false;
  /// Keep the environment's information reward; false leaves its travel cost −λ_d · D only (env.team_reward
  /// individual), so that the ICM's reward replaces the KL.
  TORCH_ARG(bool, information) = true;
  TORCH_ARG(CuriosityInput, input) = CuriosityInput::kState;
  /// Paid at the end of a robot's episode, once its world's episode is over: this much per PoI the team's class
  /// belief then classifies correctly (env.team_reward individual; 0: none).
  TORCH_ARG(double, end_reward) = 0.0;
  /// The module; its sizes are filled in by curiosity_options().
  TORCH_ARG(agents::CuriosityOptions, options) = agents::CuriosityOptions(torch_modules::ICMOptions(0, 0, 0));
};

/// Everything of an active-sensing run.
struct RLConfig {
  uint64_t seed = 1;
  int threads = 1;
  /// Worlds stepped side by side during training.
  int num_envs = 16;
  envs::PerceivedEnvOptions env;
  /// env.state_icm: an RL checkpoint (its path as given) whose ICM on raw readings, frozen, fills the state's mean
  /// block in place of μ (env.state_features; docs/design.md#icm-state); "" for μ.
  std::string state_icm;
  /// The agent; the network's sizes (state, actions, heads) come from the environment
  /// (agent_options()), its seed is `seed`.
  agents::DQNAgentOptions agent{torch_modules::MultiHeadDQNOptions(0, 0, 0)};
  /// The replay (capacity, prioritisation, n-step); sizes, γ and β's schedule are filled in by
  /// replay_options().
  agents::ReplayOptions replay{100000, 0, 0};
  TrainOptions train;
  CuriosityConfig curiosity;
  /// The evaluation of `m2as evaluate` (and at the end of `m2as train`).
  EvaluationOptions evaluate;
  /// Several processes (docs/design.md#distributed): the rendezvous timeout and network interface.
  DistributedOptions distributed;
  /// The configuration as read, defaults included.
  std::string resolved_yaml;

  /// The agent's options for an environment with these sizes.
  agents::DQNAgentOptions agent_options(int64_t state_dim, int64_t num_actions, int64_t num_heads) const;
  /// The agent's options for this environment on `vae`: its state and action sizes, one head per
  /// modality, and the candidate blocks of the state that the equivariant network reads.
  agents::DQNAgentOptions agent_options(const torch_modules::M2VAE& vae) const;
  /// The replay's options for `env`: its sizes, the agent's γ, β annealed over the whole run.
  agents::ReplayOptions replay_options(const envs::PerceivedEnv& env) const;
  /// The curiosity module's options on `vae`: its observation size (the policy state or the widest reading), actions
  /// and modalities; its seed derives from `seed`.
  agents::CuriosityOptions curiosity_options(const torch_modules::M2VAE& vae) const;
  /// The size of what the curiosity module observes on `vae` (0 without curiosity.icm).
  int64_t curiosity_dim(const torch_modules::M2VAE& vae) const;
};

/// E worlds of the perceived environment of `config` on `vae`, with the class belief when it is
/// defined (docs/design.md#class-belief) and the frozen ICM of config.state_icm (read from its checkpoint).
/// m2as::Error naming the file when that checkpoint cannot be read or holds no ICM on raw readings.
envs::PerceivedEnv make_perceived_env(const RLConfig& config, const torch_modules::M2VAE& vae,
                                      const envs::ClassBelief& belief, int num_envs);

/// Reads every key (range checks, choices from the enums' name tables) and rejects unknown ones.
RLConfig read_rl_config(Config& config);

/// A run's stored configuration (`source` names it) as this version reads it, defaults included: a run written before
/// an option existed has no key for it, and the option's default fills in, so that `--resume` and `m2as experiment`
/// compare it with today's configuration key for key. One this version cannot read is returned as stored.
std::string stored_config_as_read_now(const std::string& stored, const std::string& source);

}  // namespace m2as::trainers

namespace m2as {
/// state, readings.
template <>
const EnumNames<trainers::CuriosityInput>& enum_names<trainers::CuriosityInput>();
}  // namespace m2as
