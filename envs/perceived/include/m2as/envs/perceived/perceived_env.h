// The perceived environment of the paper (docs/design.md#perceived-environment): E worlds side by side, each with K
// robots and N PoIs, whose observations are embedded by a pretrained, frozen M²VAE through in-place fusion. Internal
// state S = (Z, V, T): per PoI its embedding (μ, log σ²) — the prior (0, 0) before any observation — and visit bits,
// and the robot poses. Robot k's policy state holds the I nearest PoIs its modality has not seen (quasi-myopic),
// (μ_1..μ_I, D_1..D_I) as StateLayout writes it, padded and masked. Actions a_1..a_I (drive to candidate i, observe,
// fuse) and NOP (done). Reward: the KL between a PoI's embedding before and after the observation. Every network call
// is batched across the E worlds (one fuse per robot index and step, one encoder call per subset in it); a step and
// the expected gains share that fusion (fuse_rows). The class belief, the world cache and the lattice rule have files
// of their own.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "m2as/core/enum_names.h"
#include "m2as/envs/perceived/class_belief.h"
#include "m2as/envs/perceived/state_layout.h"
#include "m2as/envs/perceived/world_cache.h"
#include "m2as/envs/world/world.h"
#include "m2as/torch_modules/icm.h"
#include "m2as/torch_modules/m2vae.h"

namespace m2as::envs {

/// Direction of the reward KL: forward KL(z_t ‖ z_{t+1}) (the paper) or reverse KL(z_{t+1} ‖ z_t).
enum class KlDirection { kForward, kReverse };
/// How expected_gains() simulates the S observations of a candidate: `privileged` reads the
/// real object with the simulator (the oracle's look-ahead: it knows what is there);
/// `belief` draws them from the perceived environment's own generative model (the epistemic
/// value of active inference: what the agent can expect to learn, the same for every PoI it
/// holds the same belief about): for latent_kl z ~ q(z_n), x̂ = dec_m(z); for class_kl the class
/// filter's predictive, c ~ b_n, y ~ L_m(· | c) (ClassBelief::expected_information).
enum class GainEstimate { kPrivileged, kBelief };
/// What an observation's information gain (its reward, before travel cost) measures.
/// `latent_kl` (the paper, §5): the KL between the PoI's embedding before and after, in the
/// direction of KlDirection. `class_kl`: the KL(b_{t+1} ‖ b_t) between the PoI's class
/// beliefs after and before (ClassBelief, one Bayesian filter per PoI); its expectation over the
/// observation is the mutual information between class and observation, so it is 0 for an
/// observation that cannot change what the PoI is, and a PoI's gains add up to at most H(C).
enum class RewardMeasure { kLatentKl, kClassKl };
/// What reward a robot's transition carries: the team reward as the mean of the K robots'
/// rewards (the paper) or their sum, or `individual`: the robot's own reward (its own
/// information gain minus its travel; the team's return is still reported as the mean). With
/// a shared belief the robots' own gains add up to the team's, and a robot's own reward is
/// not blurred by what the others happened to find in the same step. `difference` (needs
/// class_kl): the robot's difference reward D_k = G − G_{−k}, the team's information gain in the
/// step minus the gain it would have had without the robot's observation, on the same beliefs
/// (StepResult::difference_reward; docs/design.md#difference-reward).
enum class TeamReward { kMean, kSum, kIndividual, kDifference };

/// Example: `PerceivedEnvOptions().candidates(4).travel_cost(0.5)`.
struct PerceivedEnvOptions {
  /// The world of every episode (map, objects, robots, sensors); docs/design.md#world.
  TORCH_ARG(WorldOptions, world);
  /// I: PoIs in a robot's policy state (its actions a_1..a_I; action I is NOP).
  TORCH_ARG(int, candidates) = 4;
  /// Also put σ of each candidate into the state (off in the paper).
  TORCH_ARG(bool, include_sigma) = false;
  /// Also put each candidate's visit bits (one per modality) into the state (off in the paper).
  TORCH_ARG(bool, include_visits) = false;
  /// Also put each candidate's class-belief entropy H(b_n) / log C into the state: what the team's observations left
  /// unresolved (needs a class belief; off in the paper; docs/design.md#policy-state).
  TORCH_ARG(bool, include_entropy) = false;
  /// Also put the legs into the state: per candidate the normalised path distances from where the robot would stop at
  /// it to every other candidate (I values per slot, the last block), what a route over the set is made of (off in the
  /// paper; docs/design.md#policy-state).
  TORCH_ARG(bool, include_legs) = false;
  /// Robots decide in turn within a joint step, in index order, each seeing which PoIs the teammates before it chose:
  /// a claims block of M bits per candidate (bit m: a teammate of modality m chose it), written by claimed_states()
  /// (0 in batch().state; docs/design.md#in-turn).
  TORCH_ARG(bool, decide_in_turn) = false;
  TORCH_ARG(KlDirection, kl_direction) = KlDirection::kForward;
  /// What the reward measures (the paper: the latent KL; class_kl needs a ClassBelief).
  TORCH_ARG(RewardMeasure, reward_measure) = RewardMeasure::kLatentKl;
  /// λ_d: an observation's reward is scale · KL − λ_d · D (D the normalised path distance).
  TORCH_ARG(double, travel_cost) = 0.0;
  /// Rewards are multiplied by this (the reward is only defined up to a factor, r ∝ KL).
  TORCH_ARG(double, reward_scale) = 1.0;
  TORCH_ARG(TeamReward, team_reward) = TeamReward::kMean;
  /// Joint steps before an episode is cut; 0: N + 1 (every robot can see every PoI once).
  TORCH_ARG(int, max_steps) = 0;
  /// Simulated observations per candidate for expected_gains() (the oracle and the
  /// most-informative-action accuracy).
  TORCH_ARG(int, oracle_samples) = 16;
  /// Reward an observation with the chosen candidate's expected gain under the belief before it
  /// (expected_gains(kBelief), draws of their own) instead of the realised gain; the real
  /// observation is still fused. Off in the paper. The realised gain scatters around its
  /// expectation with the object's hidden class (docs/design.md#reward). Robots act in index
  /// order, so robot k's expected gains are those of the belief the robots before it left in the
  /// same step: two robots observing one PoI together are paid what each adds, not both the first's.
  TORCH_ARG(bool, expected_reward) = false;
  /// F > 0: the state's mean block holds, in place of μ, the features φ (F per modality, the M modalities side by
  /// side, zeros where a modality has not observed the PoI) of a frozen ICM on raw readings (set_state_features): the
  /// team whose state is the ICM's embedding (docs/design.md#icm-state). 0: μ (the paper). Not with include_sigma.
  TORCH_ARG(int, state_features) = 0;

 public:
  /// The layout of a robot's policy state for a latent size and modality count.
  StateLayout layout(int latent_dim, int num_modalities) const;
  /// Size of a robot's policy state: layout(·).dim().
  int state_dim(int latent_dim, int num_modalities) const { return layout(latent_dim, num_modalities).dim(); }
  /// Widths of the per-candidate blocks of the state, in its order: {latent (M · F with state_features), 1 [, latent]
  /// [, M] [, 1] [, I]}
  /// (what the equivariant DQN reads per slot; Σ widths · I = state_dim): layout(·).block_widths().
  std::vector<int64_t> candidate_blocks(int latent_dim, int num_modalities) const {
    return layout(latent_dim, num_modalities).block_widths();
  }
  /// Number of actions of a robot: a_1..a_I and NOP.
  int num_actions() const { return candidates() + 1; }
};

/// What the agent sees of every robot of every world at once; row r = env · K + robot.
struct RobotBatch {
  torch::Tensor state;               ///< float [E·K, S]
  torch::Tensor head;                ///< int64 [E·K]: the robot's modality = its DQN head
  torch::Tensor mask;                ///< bool [E·K, I + 1]: valid actions (NOP always, if active)
  torch::Tensor active;              ///< bool [E·K]: the robot still decides
  torch::Tensor candidate_object;    ///< int64 [E·K, I]: object index of each candidate, −1 padding
  torch::Tensor candidate_visits;    ///< int64 [E·K, I]: which modalities observed each candidate (bits; 0 padding)
  torch::Tensor candidate_distance;  ///< float [E·K, I]: normalised path distances (0 padding)
  /// Privileged, bool [E·K, I]: the robot's modality is in the identifying set of the
  /// candidate's true class (identifying_modalities), i.e. a clairvoyant would look.
  torch::Tensor candidate_needed;
};

/// The outcome of one joint action.
struct StepResult {
  torch::Tensor team_reward;   ///< float [E]; 0 for worlds that were already done
  torch::Tensor robot_reward;  ///< float [E·K]: scale · KL − λ_d · D; 0 for NOP and idle robots
  torch::Tensor kl;            ///< float [E·K]: each observation's information gain (RewardMeasure; 0 if none)
  /// float [E·K]: each observation's class information KL(b_{t+1} ‖ b_t) whatever the reward
  /// measures (0 without a class belief or observation).
  torch::Tensor class_information;
  torch::Tensor distance;    ///< float [E·K]: metres driven in this step
  torch::Tensor robot_done;  ///< bool [E·K]: the robot is idle from now on (or the episode ended)
  torch::Tensor done;        ///< bool [E]: the episode is over
  /// expected_reward only (undefined otherwise): float [E·K, A], every action's reward in the
  /// state the robots decided on (scale · expected gain − λ_d · D for each candidate, 0 for NOP),
  /// the chosen one's being robot_reward; and bool [E·K, A], the actions it holds (an acting
  /// robot's valid ones; none for idle robots and finished worlds).
  torch::Tensor candidate_reward, candidate_valid;
  /// team_reward difference only (undefined otherwise): float [E·K], each robot's difference reward
  /// scale · (G − G_{−k}) − λ_d · D (0 for NOP and idle robots); its candidate_reward rows are then
  /// every action's difference reward (docs/design.md#difference-reward). robot_reward stays the
  /// credit in turn, whose sum is the team's.
  torch::Tensor difference_reward;
  /// float [E·K]: λ_d · D of each robot's drive (the travel part of its reward; 0 for NOP and idle robots).
  torch::Tensor travel_cost;
  /// float [E·K, reading_width()]: the raw reading each robot took (its modality's values, then zeros; all zeros for
  /// NOP and idle robots), what a curiosity module on raw readings sees (docs/design.md#curiosity).
  torch::Tensor readings;
};

/// What one robot did in the last step of a world (for rendering and logs).
struct RobotEvent {
  int robot = 0;
  int object = -1;  ///< −1: NOP or idle
  double distance = 0;
  double kl = 0;
  std::vector<Eigen::Vector2d> path;  ///< filled when path recording is on
};

/// Running totals of an episode.
struct EpisodeStats {
  int steps = 0;
  int observations = 0;
  double path_length = 0;  ///< metres, all robots
  double team_return = 0;
};

class PerceivedEnv {
 public:
  /// `vae` is used frozen (eval mode, no gradients). Its modality names and sizes must be the
  /// world's sensors' (m2as::Error naming both otherwise). With `map` given, every episode uses
  /// that map (e.g. a loaded ROS map) instead of a procedural one from the seed.
  PerceivedEnv(PerceivedEnvOptions options, torch_modules::M2VAE vae, int num_envs,
               std::optional<GridMap> map = std::nullopt);

  /// The class belief RewardMeasure::kClassKl needs (m2as::Error when its modality count or
  /// latent size differ from the M²VAE's). With one set, every PoI carries its class filter
  /// whatever the reward (class_log_belief): the evaluation reads the class from it. It applies
  /// from the next reset on.
  void set_class_belief(ClassBelief belief);
  const ClassBelief& class_belief() const { return belief_; }
  /// The frozen ICM whose φ of each reading fills the state's mean block (PerceivedEnvOptions::state_features; needed
  /// before the first reset then). Its feature size must be state_features, its input the raw readings
  /// (reading_width()) and its heads the M²VAE's modalities (m2as::Error naming each otherwise).
  void set_state_features(torch_modules::ICM icm);

  /// Starts a new episode in world `env` from `seed` (the same seed gives the same episode for
  /// the same actions).
  void reset(int env, uint64_t seed);
  /// reset(e, seeds[e]) for every world; the worlds are built side by side on LibTorch's threads
  /// (at::get_num_threads()), the same worlds for any thread count.
  void reset_all(const std::vector<uint64_t>& seeds);
  /// Keeps up to `capacity` of the worlds built from now on, by seed, and copies a kept world
  /// instead of building it again. A world depends on its seed only (and the options and map,
  /// fixed for this object), so only the time changes: for evaluations that play the same seeds
  /// again. A kept world holds its distance fields, about 1.1 MB at the default sizes. 0 (the
  /// default) keeps none and forgets those kept.
  void keep_worlds(size_t capacity) { worlds_.keep(capacity); }
  size_t kept_worlds() const { return worlds_.size(); }

  /// Current policy states, masks and candidate info of every robot.
  const RobotBatch& batch() const { return batch_; }
  /// decide_in_turn: the states of batch rows `rows` (int64 [R], world · K + robot) with their claims block filled from
  /// `joint` (int64 [E·K], the actions chosen so far; I, NOP, for robots that have not chosen): bit m of slot i is set
  /// when a robot of modality m with a lower index in the same world chose that slot's PoI. Without the option, the
  /// rows' states as they are. float [R, S].
  torch::Tensor claimed_states(const torch::Tensor& rows, const torch::Tensor& joint) const;
  /// Applies the joint action (int64 [E·K]; entries of idle robots and finished worlds are
  /// ignored). m2as::Error for an action that the mask forbids.
  StepResult step(const torch::Tensor& actions);

  /// Expected information gain of every candidate of every active robot, float [E·K, I]
  /// (−1 for padding and idle robots): the mean information gain (RewardMeasure) of `oracle_samples` simulated
  /// observations (see GainEstimate), fused as the real step would. Draws come from streams of
  /// their own: the worlds and their random streams are not changed. `belief` uses the same
  /// draws for every candidate (equal beliefs give equal estimates).
  /// `draws` picks the set of simulated draws: 0 is the evaluation's; another value gives an
  /// independent estimate of the same gains (what the `greedy` baseline acts on, so that it does
  /// not see the evaluator's exact draws).
  /// `lattice` > 0 (kBelief only, 2-D latent spaces) replaces the random draws by that many points
  /// of the lattice rule (lattice_normal; a Fibonacci number), shifted by a shift that `draws`
  /// names: a precise estimate of the expectation over z ~ q(z_n) that depends only on the belief,
  /// what the evaluator judges decisions by (docs/design.md#expected-gains).
  torch::Tensor expected_gains(GainEstimate estimate = GainEstimate::kPrivileged, uint64_t draws = 0, int lattice = 0);

  /// For every candidate of every active robot, float [E·K, I] (0 for padding and idle robots): the normalised length
  /// of the shortest route that drives to that candidate first and then visits every other PoI the robot's modality
  /// has not visited yet (shortest_path_through: exact up to kExactTourPlaces PoIs). The robot stops on the side of a
  /// PoI it comes from, so a leg from PoI a starts where it would stop at a coming from the PoI before (that one's
  /// stop reached from where the robot is now): the first three legs are the driven ones, later ones close to them.
  /// What the `tour` baseline acts on (docs/design.md#baselines); it reads only the object positions.
  torch::Tensor tour_lengths() const;
  /// For every active robot, float [E·K, I, I]: entry (i, j) the normalised path distance from where the robot stops at
  /// candidate i (coming from where it is now) to candidate j; 0 on the diagonal, for padding and idle robots. With the
  /// candidates' distances these are the legs of every route of up to three of them (the `lookahead` baseline).
  torch::Tensor candidate_legs() const;

  /// The policy states `state` [B, S] with their candidate slots reordered: slot i of row b
  /// takes what slot perm[b][i] held (perm int64 [B, I], one permutation per row). The decision
  /// problem is symmetric under such reorderings (each candidate's distance is in the state), so
  /// training can use them to augment its data.
  torch::Tensor permute_candidates(const torch::Tensor& state, const torch::Tensor& perm) const;

  /// Turns on recording of the driven paths in RobotEvent::path (for rendering).
  void record_paths(bool on) { record_paths_ = on; }
  const std::vector<RobotEvent>& last_events(int env) const { return envs_[env].events; }

  int num_envs() const { return static_cast<int>(envs_.size()); }
  int num_robots() const { return num_robots_; }
  int num_objects() const { return options_.world().objects().count(); }
  int num_candidates() const { return options_.candidates(); }
  int num_actions() const { return options_.num_actions(); }
  int state_dim() const { return layout_.dim(); }
  /// The largest reading size of the robots' modalities: the width of StepResult::readings.
  int reading_width() const { return reading_width_; }
  /// The layout of the policy states (docs/design.md#policy-state).
  const StateLayout& layout() const { return layout_; }
  int latent_dim() const { return latent_dim_; }
  int max_steps() const { return max_steps_; }
  /// The VAE modality index (= DQN head) of robot k.
  int head_of(int robot) const { return heads_[robot]; }
  const PerceivedEnvOptions& options() const { return options_; }
  const torch_modules::M2VAE& vae() const { return vae_; }

  const World& world(int env) const { return envs_[env].world; }
  bool done(int env) const { return envs_[env].done; }
  uint64_t seed(int env) const { return envs_[env].seed; }
  const EpisodeStats& stats(int env) const { return envs_[env].stats; }
  /// Embeddings of world `env`'s PoIs: means and log-variances [N, D_z], visit bits [N].
  torch::Tensor mu(int env) const { return mu_[env]; }
  torch::Tensor logvar(int env) const { return logvar_[env]; }
  const std::vector<int64_t>& visits(int env) const { return envs_[env].visits; }
  /// Per PoI, bit m: modality m has really observed it (visits also holds the NOPs). Fusion,
  /// the class belief, the state's visit bits and RobotBatch::candidate_visits use these.
  const std::vector<int64_t>& observed(int env) const { return envs_[env].observed; }
  /// World `env`'s class beliefs, log b_n(c), double [N, C] (undefined without a class belief).
  torch::Tensor class_log_belief(int env) const { return log_belief_.defined() ? log_belief_[env] : torch::Tensor(); }

 private:
  struct EnvState {
    World world;
    Rng rng{0};
    uint64_t seed = 0;
    std::vector<int64_t> visits;                // per object, bit m: modality m is done with it (seen or NOP)
    std::vector<int64_t> observed;              // per object, bit m: modality m has observed it
    std::vector<bool> active;                   // per robot
    std::vector<std::vector<int>> candidates;   // per robot: object indices, nearest first
    std::vector<std::vector<double>> distance;  // per robot: normalised path distances
    bool done = true;
    EpisodeStats stats;
    std::vector<RobotEvent> events;
  };

  /// The rows of one batched fusion: row j is PoI object[j] of world env[j].
  struct FusionRows {
    std::vector<int64_t> env, object;
  };
  /// What fuse_rows gives for its rows.
  struct Fusion {
    torch_modules::Gaussian before, after;  // [R, D_z]: the embeddings before and after the observation
    torch::Tensor gain;                     // float [R], contiguous: the latent information gain (KlDirection)
    torch::Tensor env, object;              // int64 [R]: the rows, indices into mu_ and logvar_
    torch::Tensor readings;                 // float [R, x]: what was fused
  };
  /// The readings a fusion fuses, float [R, x], given the rows' embeddings before.
  using Readings = std::function<torch::Tensor(const torch_modules::Gaussian& before)>;
  struct GainGroups;  // expected_gains.cpp

  /// reset() with its world built, without the batch rebuild.
  void start_episode(int env, uint64_t seed, World world);
  void update_candidates(int env);
  void rebuild_batch();
  /// The legs of robot k's candidates in world `env` into `out` (I × I, row-major, rows and columns beyond its
  /// candidates and the diagonal left as they are): candidate_legs() for one robot.
  void robot_legs(int env, int k, float* out) const;

  /// One batched fusion, what step() and expected_gains() share (docs/design.md#fusion): gathers the
  /// rows' embeddings and observed bits, fuses `readings` of modality `head` into them (one VAE call)
  /// and measures each row's latent information gain (KlDirection).
  Fusion fuse_rows(const FusionRows& rows, int head, const Readings& readings);
  /// The same for readings already taken, `readings` row-major [R, x].
  Fusion fuse_rows(const FusionRows& rows, int head, const std::vector<float>& readings);
  /// The class filter's step for rows (env, object) observed by modality `head` with readings x
  /// [R, x] (repeated `repeat` times per row): the beliefs after, double [R·repeat, C], and the class
  /// information of each, double [R·repeat].
  std::pair<torch::Tensor, torch::Tensor> class_update(const torch::Tensor& env, const torch::Tensor& object, int head,
                                                       const torch::Tensor& x, int64_t repeat = 1);
  /// Robot k's expected gains into rows k, K + k, … of `gains` [E·K, I].
  void robot_gains(int robot, GainEstimate estimate, uint64_t draws, int lattice, torch::Tensor& gains);
  /// robot_gains for class_kl: the class filter's expected information (belief) or the mean class
  /// information of simulated real readings (privileged).
  void class_gains(int robot, GainEstimate estimate, uint64_t draws, int samples, const torch::Tensor& rule_nodes,
                   torch::Tensor& gains);
  /// r = scale · gain − λ_d · D (docs/design.md#reward).
  float reward_of(double gain, double distance) const;

  // step()'s phases (perceived_env.cpp).
  StepResult begin_step(std::vector<bool>& was_done);
  void candidate_rewards(int robot, const float* expected_gain, StepResult& out) const;
  void robots_act(int robot, const int64_t* actions, const float* expected_gain, StepResult& out);
  /// team_reward difference: every observer's D_k (and, expected_reward, every action's) from the step's
  /// beliefs at its start (`start`, [E, N, C]) and now, less each robot's own log-likelihood step.
  void difference_rewards(const torch::Tensor& start, const int64_t* actions, StepResult& out);
  double drive_and_observe(int env, int robot, int object, std::vector<float>& readings);
  void end_step(const std::vector<bool>& was_done, StepResult& out);

  // expected_gains()'s phases (expected_gains.cpp).
  torch::Tensor lattice_nodes(int lattice, uint64_t draws) const;
  GainGroups gain_groups(int robot, GainEstimate estimate, uint64_t draws, int samples, bool rule) const;
  torch::Tensor belief_readings(int robot, const torch_modules::Gaussian& before, const FusionRows& rows, int samples,
                                uint64_t draws, const torch::Tensor& rule_nodes);

  PerceivedEnvOptions options_;
  torch_modules::M2VAE vae_;
  int num_robots_ = 0, latent_dim_ = 0, max_steps_ = 0, reading_width_ = 0;
  std::vector<int> heads_;
  std::vector<unsigned> identifying_;  // per class: identifying_modalities
  StateLayout layout_;
  std::vector<EnvState> envs_;
  torch::Tensor mu_, logvar_;  // [E, N, D_z]
  torch_modules::ICM state_icm_{nullptr};
  torch::Tensor phi_;         // [E, N, M·F]: the frozen ICM's φ of each modality's reading (state_features)
  torch::Tensor log_belief_;  // [E, N, C] double: each PoI's class filter (with a class belief)
  // team_reward difference, per row of the step: the PoI the robot observed (−1: none), its log-belief step
  // (after − before, double [E·K, C]) and its normalised distance.
  std::vector<int64_t> step_object_;
  torch::Tensor step_delta_;
  std::vector<double> step_distance_;
  std::vector<char> step_active_;  // the robot decided in this step
  RobotBatch batch_;
  ClassBelief belief_;
  bool record_paths_ = false;
  WorldCache worlds_;  // reset's worlds, built side by side and kept by seed (keep_worlds)
};

}  // namespace m2as::envs

namespace m2as {
/// forward, reverse.
template <>
const EnumNames<envs::KlDirection>& enum_names<envs::KlDirection>();
/// privileged, belief.
template <>
const EnumNames<envs::GainEstimate>& enum_names<envs::GainEstimate>();
/// latent_kl, class_kl.
template <>
const EnumNames<envs::RewardMeasure>& enum_names<envs::RewardMeasure>();
/// mean, sum, individual.
template <>
const EnumNames<envs::TeamReward>& enum_names<envs::TeamReward>();
}  // namespace m2as
