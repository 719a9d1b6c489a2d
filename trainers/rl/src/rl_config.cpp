// configs/active_sensing.yaml onto the library's Options (docs/design.md#interfaces).
#include "m2as/trainers/rl/rl_config.h"

#include <fmt/format.h>

#include <algorithm>

#include "m2as/core/error.h"
#include "m2as/core/random.h"
#include "m2as/trainers/evaluation/episode_seeds.h"
#include "m2as/trainers/rl/rl_checkpoint.h"
#include "m2as/trainers/world/world_config.h"

namespace m2as {
template <>
const EnumNames<trainers::CuriosityInput>& enum_names<trainers::CuriosityInput>() {
  static const EnumNames<trainers::CuriosityInput> n{{trainers::CuriosityInput::kState, "state"},
                                                     {trainers::CuriosityInput::kReadings, "readings"}};
  return n;
}
}  // namespace m2as

namespace m2as::trainers {

agents::DQNAgentOptions RLConfig::agent_options(int64_t state_dim, int64_t num_actions, int64_t num_heads) const {
  agents::DQNAgentOptions o = agent;
  o.network().state_dim(state_dim).num_actions(num_actions).num_heads(num_heads);
  return o;
}

agents::DQNAgentOptions RLConfig::agent_options(const torch_modules::M2VAE& vae) const {
  const auto M = vae->num_modalities();
  const auto D = static_cast<int>(vae->options().latent_dim());
  auto o = agent_options(env.state_dim(D, static_cast<int>(M)), env.num_actions(), M);
  o.network().candidate_blocks(env.candidate_blocks(D, static_cast<int>(M)));
  // The legs are pairwise: the equivariant network reads them with its set layer, not slot by slot.
  o.network().pairwise(env.include_legs() &&
                       o.network().architecture() == torch_modules::DQNArchitecture::kEquivariant);
  return o;
}

envs::PerceivedEnv make_perceived_env(const RLConfig& config, const torch_modules::M2VAE& vae,
                                      const envs::ClassBelief& belief, int num_envs) {
  envs::PerceivedEnv env(config.env, vae, num_envs);  // checks the M2VAE against the world
  if (belief.defined()) env.set_class_belief(belief);
  if (!config.state_icm.empty()) {
    // The source run's ICM as its own config made it (docs/design.md#icm-state).
    const auto source = RLCheckpoint::read(config.state_icm);
    Config c = Config::parse(source.config_yaml(), config.state_icm + " (its config)");
    const RLConfig stored = read_rl_config(c);
    if (!stored.curiosity.icm() || stored.curiosity.input() != CuriosityInput::kReadings)
      throw Error(
          fmt::format("{}: key 'env.state_icm': this run has no ICM on raw readings (curiosity.icm with "
                      "curiosity.input readings), so none can fill the state",
                      config.state_icm));
    try {
      env.set_state_features(source.restore(stored).curiosity->module());
    } catch (const Error& e) {
      throw Error(fmt::format("key 'env.state_icm' ({}): {}", config.state_icm, e.what()));
    }
  }
  return env;
}

agents::ReplayOptions RLConfig::replay_options(const envs::PerceivedEnv& env) const {
  agents::ReplayOptions o = replay;
  const int64_t team = std::max<int64_t>(1, agent.vdn_robots());  // VDN stores team rows (docs/design.md#vdn)
  return o.state_dim(team * env.state_dim())
      .num_actions(team * env.num_actions())
      .curiosity_dim(curiosity_dim(env.vae()))
      .gamma(agent.gamma())
      .beta_steps(std::max<int64_t>(1, train.rounds() * env.num_envs() * env.max_steps() * train.updates_per_step()));
}

int64_t RLConfig::curiosity_dim(const torch_modules::M2VAE& vae) const {
  if (!curiosity.icm()) return 0;
  if (curiosity.input() == CuriosityInput::kState)
    return env.state_dim(static_cast<int>(vae->options().latent_dim()), static_cast<int>(vae->num_modalities()));
  int width = 0;  // PerceivedEnv::reading_width()
  for (auto m : env.world().robots().modalities()) width = std::max(width, env.world().sensors().dim(m));
  return width;
}

agents::CuriosityOptions RLConfig::curiosity_options(const torch_modules::M2VAE& vae) const {
  agents::CuriosityOptions o = curiosity.options();
  o.icm().input_dim(std::max<int64_t>(1, curiosity_dim(vae))).num_actions(env.num_actions());
  o.icm().num_heads(static_cast<int64_t>(vae->num_modalities()));
  return o.seed(derive_seed(seed, 0x69636dull));  // "icm"
}

namespace {

// curiosity.*: the ICM and the rewards it combines with (docs/design.md#curiosity).
void read_curiosity(Config& c, RLConfig& r) {
  auto& q = r.curiosity;
  q.icm(c.get_bool("curiosity.icm", q.icm()));
  q.information(c.get_bool("curiosity.information", q.information()));
  q.input(c.get_enum("curiosity.input", q.input()));
  q.end_reward(c.get_double("curiosity.end_reward", q.end_reward(), 0.0));
  auto& o = q.options();
  auto& icm = o.icm();
  icm.eta(c.get_double("curiosity.eta", 0.3, 1e-12));
  icm.beta(c.get_double("curiosity.beta", icm.beta(), 0.0, 1.0));
  icm.feature_dim(c.get_int("curiosity.feature_dim", icm.feature_dim(), 1, 65536));
  icm.encoder_hidden(c.get_int_list("curiosity.encoder_hidden", icm.encoder_hidden(), 1, 65536));
  icm.inverse_hidden(c.get_int_list("curiosity.inverse_hidden", icm.inverse_hidden(), 1, 65536));
  icm.forward_hidden(c.get_int_list("curiosity.forward_hidden", icm.forward_hidden(), 1, 65536));
  o.normalize(c.get_bool("curiosity.normalize", o.normalize()));
  o.lr(c.get_double("curiosity.lr", o.lr(), 1e-12, 10.0));
  o.batch_size(c.get_int("curiosity.batch_size", o.batch_size(), 1));
  o.updates_per_update(c.get_int("curiosity.updates_per_update", o.updates_per_update(), 0, 1000));
  o.grad_clip_norm(c.get_double("curiosity.grad_clip_norm", o.grad_clip_norm(), 0.0));
  auto refuse = [&](const std::string& key, const std::string& why) {
    throw Error(fmt::format("{}: key 'curiosity.{}': {}", c.source(), key, why));
  };
  const bool individual = r.env.team_reward() == envs::TeamReward::kIndividual;
  if (!q.information() && !q.icm() && q.end_reward() == 0)
    refuse("information", "false leaves only the travel cost; set curiosity.icm or curiosity.end_reward too");
  if (!q.information() && !individual)
    refuse("information", "false needs env.team_reward: individual (the travel cost left is each robot's own)");
  if (q.end_reward() > 0 && !individual)
    refuse("end_reward", "needs env.team_reward: individual (it is paid on each robot's last transition)");
  if (!q.information() && r.agent.network().reward_head())
    refuse("information", "false not with agent.reward_head (its targets are the environment's expected rewards)");
  if (!q.icm()) return;
  if (r.agent.vdn_robots() > 0) refuse("icm", "not with agent.vdn (the ICM learns per robot)");
  if (r.agent.network().reward_head())
    refuse("icm", "not with agent.reward_head (its targets are the environment's expected rewards)");
  if (r.train.slot_permutations() > 0) refuse("icm", "not with train.slot_permutations (its windows are not permuted)");
}

}  // namespace

RLConfig read_rl_config(Config& c) {
  RLConfig r;
  r.seed = static_cast<uint64_t>(c.get_int("seed", static_cast<int64_t>(r.seed), 0));
  r.threads = static_cast<int>(c.get_int("threads", r.threads, 1, 256));

  auto& e = r.env;
  e.world(read_world_options(c, "world"));
  r.num_envs = static_cast<int>(c.get_int("env.num_envs", r.num_envs, 1, 4096));
  e.candidates(static_cast<int>(c.get_int("env.candidates", e.candidates(), 1, 64)));
  e.include_sigma(c.get_bool("env.include_sigma", e.include_sigma()));
  e.include_visits(c.get_bool("env.include_visits", e.include_visits()));
  e.include_entropy(c.get_bool("env.include_entropy", e.include_entropy()));
  e.include_legs(c.get_bool("env.include_legs", e.include_legs()));
  e.decide_in_turn(c.get_bool("env.decide_in_turn", e.decide_in_turn()));
  e.kl_direction(c.get_enum("env.kl_direction", e.kl_direction()));
  e.reward_measure(c.get_enum("env.reward_measure", e.reward_measure()));
  e.travel_cost(c.get_double("env.travel_cost", e.travel_cost(), 0.0));
  e.reward_scale(c.get_double("env.reward_scale", e.reward_scale(), 0.0));
  e.team_reward(c.get_enum("env.team_reward", e.team_reward()));
  e.max_steps(static_cast<int>(c.get_int("env.max_steps", e.max_steps(), 0, 1 << 20)));
  e.oracle_samples(static_cast<int>(c.get_int("env.oracle_samples", e.oracle_samples(), 1, 4096)));
  e.expected_reward(c.get_bool("env.expected_reward", e.expected_reward()));
  r.state_icm = c.get_string("env.state_icm", r.state_icm);
  const int64_t icm_features = torch_modules::ICMOptions(1, 1, 1).feature_dim();  // the ICM's default F
  e.state_features(static_cast<int>(c.get_int("env.state_features", r.state_icm.empty() ? 0 : icm_features, 0, 65536)));
  if (r.state_icm.empty() != (e.state_features() == 0))
    throw Error(fmt::format("{}: key 'env.state_features': {}", c.source(),
                            r.state_icm.empty() ? "the ICM's features need the run that trained it (env.state_icm)"
                                                : "env.state_icm's features need their size (0 is μ's state)"));
  if (e.state_features() > 0 && e.include_sigma())
    throw Error(
        fmt::format("{}: key 'env.include_sigma': σ belongs to μ, and env.state_icm puts the ICM's φ in its "
                    "place",
                    c.source()));

  auto& a = r.agent;
  auto& net = a.network();
  net.trunk_hidden(c.get_int_list("agent.trunk_hidden", net.trunk_hidden(), 1, 65536));
  net.head_hidden(c.get_int_list("agent.head_hidden", net.head_hidden(), 1, 65536));
  net.architecture(c.get_enum("agent.architecture", net.architecture()));
  net.reward_head(c.get_bool("agent.reward_head", net.reward_head()));
  a.reward_head_weight(c.get_double("agent.reward_head_weight", a.reward_head_weight(), 0.0));
  a.gamma(c.get_double("agent.gamma", a.gamma(), 0.0, 1.0));
  a.lr(c.get_double("agent.lr", a.lr(), 1e-12, 10.0));
  a.batch_size(c.get_int("agent.batch_size", a.batch_size(), 1));
  a.double_dqn(c.get_bool("agent.double_dqn", a.double_dqn()));
  a.target_update(c.get_enum("agent.target_update", a.target_update()));
  a.target_update_every(c.get_int("agent.target_update_every", a.target_update_every(), 1));
  a.tau(c.get_double("agent.tau", a.tau(), 0.0, 1.0));
  a.huber_delta(c.get_double("agent.huber_delta", a.huber_delta(), 1e-12));
  a.grad_clip_norm(c.get_double("agent.grad_clip_norm", a.grad_clip_norm(), 0.0));
  a.fused_update(c.get_bool("agent.fused_update", a.fused_update()));
  const bool vdn = c.get_bool("agent.vdn", false);
  a.vdn_robots(vdn ? static_cast<int64_t>(e.world().robots().modalities().size()) : 0);
  auto& eps = a.epsilon();
  eps.start(c.get_double("agent.epsilon.start", eps.start(), 0.0, 1.0));
  eps.end(c.get_double("agent.epsilon.end", eps.end(), 0.0, 1.0));
  eps.steps(c.get_int("agent.epsilon.steps", eps.steps(), 1));
  eps.decay(c.get_enum("agent.epsilon.decay", eps.decay()));
  a.seed(r.seed);

  auto& rp = r.replay;
  rp.capacity(c.get_int("replay.capacity", rp.capacity(), 1));
  rp.prioritized(c.get_bool("replay.prioritized", rp.prioritized()));
  rp.alpha(c.get_double("replay.alpha", rp.alpha(), 0.0));
  rp.beta_start(c.get_double("replay.beta_start", rp.beta_start(), 0.0, 1.0));
  rp.beta_end(c.get_double("replay.beta_end", rp.beta_end(), 0.0, 1.0));
  rp.n_step(c.get_int("replay.n_step", rp.n_step(), 1, 100));

  auto& t = r.train;
  t.rounds(c.get_int("train.rounds", t.rounds(), 1));
  t.learning_starts(c.get_int("train.learning_starts", t.learning_starts(), 0));
  t.updates_per_step(c.get_int("train.updates_per_step", t.updates_per_step(), 0, 1000));
  t.slot_permutations(c.get_int("train.slot_permutations", t.slot_permutations(), 0, 64));
  if (t.slot_permutations() > 0 && rp.n_step() > 1)
    throw Error(fmt::format("{}: key 'train.slot_permutations': only for 1-step replay (replay.n_step is {})",
                            c.source(), rp.n_step()));
  if (net.reward_head()) {  // its targets: every candidate's expected reward, each robot's own
    auto refuse = [&](const std::string& why) {
      throw Error(fmt::format("{}: key 'agent.reward_head': {}", c.source(), why));
    };
    if (net.architecture() != torch_modules::DQNArchitecture::kEquivariant)
      refuse("needs agent.architecture: equivariant");
    if (!e.expected_reward())
      refuse("needs env.expected_reward: true (the candidates' expected rewards are its targets)");
    if (e.team_reward() != envs::TeamReward::kIndividual && e.team_reward() != envs::TeamReward::kDifference)
      refuse(
          "needs env.team_reward: individual or difference (a team reward is not a function of the robot's own "
          "choice)");
    if (vdn) refuse("not with agent.vdn (the team's Q is trained on the team reward)");
    if (t.slot_permutations() > 0) refuse("not with train.slot_permutations (the equivariant network needs none)");
  }
  if (vdn) {  // Q_team = Σ_k Q_k, trained on the team's reward (docs/design.md#vdn)
    auto refuse = [&](const std::string& why) { throw Error(fmt::format("{}: key 'agent.vdn': {}", c.source(), why)); };
    if (e.team_reward() != envs::TeamReward::kSum && e.team_reward() != envs::TeamReward::kMean)
      refuse("needs env.team_reward: sum or mean (the team's Q is the sum of the robots' and learns the team reward)");
    if (t.slot_permutations() > 0) refuse("not with train.slot_permutations");
  }
  rp.candidate_rewards(net.reward_head());
  t.eval_every(c.get_int("train.eval_every", t.eval_every(), 1));
  // Training keeps the evaluation's worlds (about 1.1 MB each for the default 8 m x 8 m map).
  t.eval_episodes(c.get_int("train.eval_episodes", t.eval_episodes(), 1, 4096));
  t.checkpoint_every(c.get_int("train.checkpoint_every", t.checkpoint_every(), 1));
  read_curiosity(c, r);

  auto& v = r.evaluate;
  v.episodes(c.get_int("evaluate.episodes", v.episodes(), 1));
  v.seed(static_cast<uint64_t>(c.get_int("evaluate.seed", static_cast<int64_t>(v.seed()),
                                         static_cast<int64_t>(kFirstEvaluationSeed), int64_t{1} << 62)));
  v.num_envs(static_cast<int>(c.get_int("evaluate.num_envs", v.num_envs(), 1, 4096)));
  v.mia_ratio(c.get_double("evaluate.mia_ratio", v.mia_ratio(), 0.0, 1.0));
  v.mia_threshold(c.get_double("evaluate.mia_threshold", v.mia_threshold(), 0.0));
  v.gain_lattice(static_cast<int>(c.get_int("evaluate.gain_lattice", v.gain_lattice(), 0, 1 << 20)));
  v.gain_check(c.get_bool("evaluate.gain_check", v.gain_check()));
  v.lookahead_depth(static_cast<int>(c.get_int("evaluate.lookahead_depth", v.lookahead_depth(), 1, 8)));
  r.distributed = read_distributed_options(c);
  c.check_no_unknown_keys();
  r.resolved_yaml = c.resolved_yaml();
  return r;
}

std::string stored_config_as_read_now(const std::string& stored, const std::string& source) {
  try {
    Config c = Config::parse(stored, source);
    return read_rl_config(c).resolved_yaml;
  } catch (const Error&) {
    return stored;
  }
}

}  // namespace m2as::trainers
