// `m2as train` / `m2as evaluate`: the DQN meta-agent on the perceived environment (SPEC §5–§7).
#include "m2as/trainers/active_sensing.h"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numeric>

#include "m2as/agents/baselines.h"
#include "m2as/agents/n_step.h"
#include "m2as/error.h"
#include "m2as/trainers/checkpoint.h"
#include "m2as/trainers/env_config.h"
#include "m2as/trainers/export_policy.h"
#include "m2as/trainers/plot.h"
#include "m2as/trainers/pretrain.h"
#include "m2as/trainers/report.h"
#include "m2as/trainers/rl_checkpoint.h"

namespace fs = std::filesystem;

namespace m2as::trainers {

RLConfig read_rl_config(Config& c) {
  RLConfig r;
  r.seed = static_cast<uint64_t>(c.get_int("seed", 1, 0));
  r.threads = static_cast<int>(c.get_int("threads", 1, 1, 256));
  auto& e = r.env;
  e.world(read_world_options(c, "world"));
  r.num_envs = static_cast<int>(c.get_int("env.num_envs", 16, 1, 4096));
  e.candidates(static_cast<int>(c.get_int("env.candidates", 4, 1, 64)));
  e.include_sigma(c.get_bool("env.include_sigma", false));
  e.include_visits(c.get_bool("env.include_visits", false));
  e.kl_direction(c.get_choice("env.kl_direction", "forward", {"forward", "reverse"}) == "forward"
                     ? envs::KlDirection::forward
                     : envs::KlDirection::reverse);
  e.reward_measure(c.get_choice("env.reward_measure", "latent_kl", {"latent_kl", "class_kl"}) == "latent_kl"
                       ? envs::RewardMeasure::latent_kl
                       : envs::RewardMeasure::class_kl);
  e.travel_cost(c.get_double("env.travel_cost", 0.0, 0.0));
  e.reward_scale(c.get_double("env.reward_scale", 1.0, 0.0));
  const auto team = c.get_choice("env.team_reward", "mean", {"mean", "sum", "individual"});
  e.team_reward(team == "mean"  ? envs::TeamReward::mean
                : team == "sum" ? envs::TeamReward::sum
                                : envs::TeamReward::individual);
  e.max_steps(static_cast<int>(c.get_int("env.max_steps", 0, 0)));
  e.oracle_samples(static_cast<int>(c.get_int("env.oracle_samples", 16, 1, 4096)));
  r.trunk_hidden = c.get_int_list("agent.trunk_hidden", {128, 128}, 1, 65536);
  r.head_hidden = c.get_int_list("agent.head_hidden", {64}, 1, 65536);
  r.gamma = c.get_double("agent.gamma", 0.95, 0.0, 1.0);
  r.lr = c.get_double("agent.lr", 1e-3, 1e-12, 10.0);
  r.batch_size = c.get_int("agent.batch_size", 64, 1);
  r.double_dqn = c.get_bool("agent.double_dqn", true);
  r.target_update = c.get_choice("agent.target_update", "hard", {"hard", "polyak"});
  r.target_update_every = c.get_int("agent.target_update_every", 500, 1);
  r.tau = c.get_double("agent.tau", 0.005, 0.0, 1.0);
  r.huber_delta = c.get_double("agent.huber_delta", 1.0, 1e-12);
  r.grad_clip_norm = c.get_double("agent.grad_clip_norm", 10.0, 0.0);
  r.epsilon_start = c.get_double("agent.epsilon.start", 1.0, 0.0, 1.0);
  r.epsilon_end = c.get_double("agent.epsilon.end", 0.01, 0.0, 1.0);
  r.epsilon_steps = c.get_int("agent.epsilon.steps", 20000, 1);
  r.epsilon_decay = c.get_choice("agent.epsilon.decay", "linear", {"linear", "exponential"});
  r.replay_capacity = c.get_int("replay.capacity", 100000, 1);
  r.prioritized = c.get_bool("replay.prioritized", false);
  r.per_alpha = c.get_double("replay.alpha", 0.6, 0.0);
  r.per_beta_start = c.get_double("replay.beta_start", 0.4, 0.0, 1.0);
  r.per_beta_end = c.get_double("replay.beta_end", 1.0, 0.0, 1.0);
  r.n_step = c.get_int("replay.n_step", 1, 1, 100);
  r.rounds = c.get_int("train.rounds", 200, 1);
  r.learning_starts = c.get_int("train.learning_starts", 1000, 0);
  r.updates_per_step = c.get_int("train.updates_per_step", 1, 0, 1000);
  r.slot_permutations = c.get_int("train.slot_permutations", 0, 0, 64);
  if (r.slot_permutations > 0 && r.n_step > 1)
    throw Error(c.source() + ": key 'train.slot_permutations': only for 1-step replay (replay.n_step is " +
                std::to_string(r.n_step) + ")");
  r.eval_every = c.get_int("train.eval_every", 20, 1);
  r.eval_episodes = c.get_int("train.eval_episodes", 32, 1);
  r.checkpoint_every = c.get_int("train.checkpoint_every", 10, 1);
  r.evaluate_episodes = c.get_int("evaluate.episodes", 200, 1);
  r.evaluate_seed = static_cast<uint64_t>(c.get_int("evaluate.seed", 1000000000, 1000000000));
  r.evaluate_envs = static_cast<int>(c.get_int("evaluate.num_envs", 20, 1, 4096));
  r.mia_ratio = c.get_double("evaluate.mia_ratio", 0.95, 0.0, 1.0);
  r.mia_threshold = c.get_double("evaluate.mia_threshold", 0.1, 0.0);
  c.check_no_unknown_keys();
  r.resolved_yaml = c.resolved_yaml();
  return r;
}

agents::DQNAgentOptions make_agent_options(const RLConfig& c, int64_t state_dim, int64_t num_actions,
                                           int64_t num_heads) {
  return agents::DQNAgentOptions(MultiHeadDQNOptions(state_dim, num_actions, num_heads)
                                     .trunk_hidden(c.trunk_hidden)
                                     .head_hidden(c.head_hidden))
      .gamma(c.gamma)
      .lr(c.lr)
      .batch_size(c.batch_size)
      .double_dqn(c.double_dqn)
      .target_update(c.target_update == "hard" ? agents::TargetUpdate::kHard : agents::TargetUpdate::kPolyak)
      .target_update_every(c.target_update_every)
      .tau(c.tau)
      .huber_delta(c.huber_delta)
      .grad_clip_norm(c.grad_clip_norm)
      .epsilon(agents::EpsilonSchedule()
                   .start(c.epsilon_start)
                   .end(c.epsilon_end)
                   .steps(c.epsilon_steps)
                   .decay(c.epsilon_decay == "linear" ? agents::EpsilonDecay::kLinear
                                                      : agents::EpsilonDecay::kExponential))
      .seed(c.seed);
}

agents::PolicyInput policy_input(const envs::RobotBatch& b, const torch::Tensor& rows, const torch::Tensor& gains,
                                 const torch::Tensor& belief_gains) {
  agents::PolicyInput in;
  in.state = b.state.index_select(0, rows);
  in.head = b.head.index_select(0, rows);
  in.mask = b.mask.index_select(0, rows);
  in.candidate_visits = b.candidate_visits.index_select(0, rows);
  in.candidate_distance = b.candidate_distance.index_select(0, rows);
  in.candidate_needed = b.candidate_needed.index_select(0, rows);
  if (gains.defined()) in.expected_gain = gains.index_select(0, rows);
  if (belief_gains.defined()) in.belief_gain = belief_gains.index_select(0, rows);
  return in;
}

namespace {

Stat stat_of(const std::vector<double>& v) {
  Stat s;
  if (v.empty()) return s;
  s.mean = std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
  double ss = 0;
  for (double x : v) ss += (x - s.mean) * (x - s.mean);
  s.sd = v.size() > 1 ? std::sqrt(ss / static_cast<double>(v.size() - 1)) : 0.0;
  return s;
}

// Fraction of the world's PoIs whose final embedding the classifier assigns to their class.
double classification_accuracy(const envs::PerceivedEnv& env, int e, const GaussianNaiveBayes& gnb) {
  auto pred = gnb.predict(env.mu(e));
  const auto& objects = env.world(e).objects;
  int right = 0;
  for (size_t n = 0; n < objects.size(); ++n) right += pred[n].item<int64_t>() == objects[n].class_id;
  return static_cast<double>(right) / static_cast<double>(objects.size());
}

}  // namespace

torch::Tensor most_informative(const torch::Tensor& gains, const torch::Tensor& actions, int64_t I, double ratio,
                               double threshold) {
  auto best = gains.amax(1);
  auto nop = actions.eq(I);
  auto chosen = gains.gather(1, actions.clamp_max(I - 1).unsqueeze(1)).squeeze(1);
  auto informative = best > threshold;
  return torch::where(informative, nop.logical_not() & (chosen >= ratio * best), nop);
}

PolicyEvaluation evaluate_policy(envs::PerceivedEnv& env, agents::Policy& policy, const GaussianNaiveBayes& gnb,
                                 const EvaluationOptions& o,
                                 std::map<std::string, std::vector<torch::Tensor>>* decisions) {
  torch::NoGradGuard no_grad;
  const int E = env.num_envs(), K = env.num_robots(), I = env.num_candidates();
  PolicyEvaluation out;
  out.policy = policy.name();
  std::vector<double> acc, path, obs, ret;
  int64_t right = 0, right_privileged = 0;
  for (int64_t start = 0; start < o.episodes; start += E) {
    const int used = static_cast<int>(std::min<int64_t>(E, o.episodes - start));
    std::vector<uint64_t> seeds(E);
    for (int e = 0; e < E; ++e) seeds[e] = o.seed + static_cast<uint64_t>(start + std::min(e, used - 1));
    env.reset_all(seeds);
    while (true) {
      const auto& b = env.batch();
      auto live = b.active & (torch::arange(E * K) < used * K);
      auto rows = live.nonzero().flatten();
      if (rows.numel() == 0) break;
      torch::Tensor gains, belief_all;
      if (o.with_gains) {
        gains = env.expected_gains(envs::GainEstimate::privileged);
        belief_all = env.expected_gains(envs::GainEstimate::belief);
      }
      // greedy acts on an independent estimate of the belief gains, not the evaluator's draws.
      const bool own_draws = o.with_gains && policy.name() == "greedy";
      auto input = policy_input(b, rows, gains, own_draws ? env.expected_gains(envs::GainEstimate::belief, 1) : belief_all);
      const auto belief = own_draws ? belief_all.index_select(0, rows) : input.belief_gain;
      auto a = policy.act(input);
      if (gains.defined()) {
        right += most_informative(belief, a, I, o.mia_ratio, o.mia_threshold).sum().item<int64_t>();
        right_privileged +=
            most_informative(input.expected_gain, a, I, o.mia_ratio, o.mia_threshold).sum().item<int64_t>();
        out.decisions += rows.numel();
      }
      if (decisions) {
        (*decisions)["state"].push_back(input.state);
        (*decisions)["modality"].push_back(input.head.to(torch::kFloat).unsqueeze(1));
        (*decisions)["mask"].push_back(input.mask.to(torch::kFloat));
        if (gains.defined()) {
          (*decisions)["expected_gain"].push_back(belief);
          (*decisions)["expected_gain_privileged"].push_back(input.expected_gain);
        }
        (*decisions)["label"].push_back(a);
      }
      auto actions = torch::full({E * K}, I, torch::kLong);
      actions.index_put_({rows}, a);
      env.step(actions);
    }
    for (int e = 0; e < used; ++e) {
      acc.push_back(classification_accuracy(env, e, gnb));
      path.push_back(env.stats(e).path_length);
      obs.push_back(env.stats(e).observations);
      ret.push_back(env.stats(e).team_return);
    }
  }
  out.episodes = o.episodes;
  out.accuracy = stat_of(acc);
  out.path_length = stat_of(path);
  out.observations = stat_of(obs);
  out.team_return = stat_of(ret);
  out.mia_accuracy = out.decisions > 0 ? static_cast<double>(right) / static_cast<double>(out.decisions) : 0.0;
  out.mia_privileged =
      out.decisions > 0 ? static_cast<double>(right_privileged) / static_cast<double>(out.decisions) : 0.0;
  return out;
}

std::string evaluation_table(const std::vector<PolicyEvaluation>& results) {
  std::string t =
      "| policy | PoI accuracy | path length (m) | observations | team return | most-informative actions | (privileged gains) | decisions |\n"
      "|---|---|---|---|---|---|---|---|\n";
  for (const auto& r : results)
    t += fmt::format("| {} | {:.3f} ± {:.3f} | {:.2f} ± {:.2f} | {:.2f} ± {:.2f} | {:.3f} ± {:.3f} | {:.4f} | {:.4f} | {} |\n",
                     r.policy, r.accuracy.mean, r.accuracy.sd, r.path_length.mean, r.path_length.sd,
                     r.observations.mean, r.observations.sd, r.team_return.mean, r.team_return.sd,
                     r.mia_accuracy, r.mia_privileged, r.decisions);
  return t;
}

namespace {

// The classifiers of SPEC §7 on the VAE's pretraining (train) split, read from the folder its
// config names: one Gaussian naive Bayes per subset encoder's means (the class belief); the
// joint one is the evaluation's classifier.
envs::ClassBelief fit_class_belief(M2VAE& vae, const VaeCheckpoint& ck) {
  Config c = Config::parse(ck.config_yaml(), ck.path() + " (its config)");
  auto pc = read_pretrain_config(c);
  auto [train, test] = load_pretrain_data(pc.data);
  (void)test;
  torch::NoGradGuard no_grad;
  auto x = model_inputs(vae, train);
  const auto& subsets = vae->subsets();
  std::vector<std::vector<torch::Tensor>> means(subsets.size());
  const int64_t N = train.size(), chunk = 4096;
  for (int64_t b = 0; b < N; b += chunk) {
    std::vector<torch::Tensor> xb;
    for (const auto& t : x) xb.push_back(t.slice(0, b, std::min(N, b + chunk)));
    auto q = vae->encode_all(xb);
    for (size_t i = 0; i < q.size(); ++i) means[i].push_back(q[i].mu);
  }
  const int64_t C = train.labels.max().item<int64_t>() + 1;
  std::vector<GaussianNaiveBayes> by(size_t{1} << vae->num_modalities());
  for (size_t i = 0; i < subsets.size(); ++i) by[subsets[i]].fit(torch::cat(means[i]), train.labels, C);
  auto log_prior = by.back().log_prior().clone();
  return envs::ClassBelief(std::move(by), log_prior);
}

Json stat_json(const Stat& s) {
  Json j{Json::Object{}};
  j["mean"] = s.mean;
  j["sd"] = s.sd;
  return j;
}

Json evaluation_json(const std::vector<PolicyEvaluation>& results, const RLConfig& cfg) {
  Json j{Json::Object{}};
  for (const auto& r : results) {
    Json p{Json::Object{}};
    p["episodes"] = r.episodes;
    p["accuracy"] = stat_json(r.accuracy);
    p["path_length"] = stat_json(r.path_length);
    p["observations"] = stat_json(r.observations);
    p["team_return"] = stat_json(r.team_return);
    p["most_informative_action_accuracy"] = r.mia_accuracy;
    p["most_informative_action_accuracy_privileged"] = r.mia_privileged;
    p["decisions"] = r.decisions;
    j["policies"][r.policy] = p;
  }
  j["evaluation_seed"] = static_cast<int64_t>(cfg.evaluate_seed);
  j["mia_ratio"] = cfg.mia_ratio;
  j["mia_threshold"] = cfg.mia_threshold;
  j["oracle_samples"] = cfg.env.oracle_samples();
  return j;
}

// `copies` reorderings of the candidate slots of every transition of `t` (the decision problem
// is symmetric under them): state and next state get a random permutation per row each, the
// action and the next mask follow. Drawn from `seed` alone, so a resumed run makes the same ones.
agents::Transitions permuted_copies(const envs::PerceivedEnv& env, const agents::Transitions& t, int64_t copies,
                                    uint64_t seed) {
  const int64_t B = t.size(), I = env.num_candidates();
  auto rep = t.index_select(torch::arange(B).repeat({copies}));
  auto gen = at::make_generator<at::CPUGeneratorImpl>(seed);
  auto p1 = at::rand({B * copies, I}, gen).argsort(/*dim=*/int64_t{1}, /*descending=*/false);
  auto p2 = at::rand({B * copies, I}, gen).argsort(/*dim=*/int64_t{1}, /*descending=*/false);
  rep.state = env.permute_candidates(rep.state, p1);
  // The old slot a now sits where p1 holds a; NOP (I) stays.
  auto where = p1.argsort(/*dim=*/int64_t{1}, /*descending=*/false);
  auto is_slot = rep.action < I;
  rep.action = torch::where(is_slot, where.gather(1, rep.action.clamp_max(I - 1).unsqueeze(1)).squeeze(1), rep.action);
  rep.next_state = env.permute_candidates(rep.next_state, p2);
  rep.next_mask = torch::cat({rep.next_mask.slice(1, 0, I).gather(1, p2), rep.next_mask.slice(1, I)}, 1);
  return rep;
}

uint64_t train_seed(uint64_t seed, int64_t round, int e, int E) {
  // Below 10^9: evaluation seeds start there and are never used in training.
  return envs::Rng::derive_seed(seed, static_cast<uint64_t>(round * E + e)) % 1000000000ull;
}

}  // namespace

void run_train(const RLConfig& cfg, const std::string& vae_checkpoint, const std::string& out_dir, bool resume) {
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) throw Error(fmt::format("{}: cannot create the run folder: {}", out_dir, ec.message()));
  torch::set_num_threads(cfg.threads);
  const auto t0 = std::chrono::steady_clock::now();
  const std::string ckpt_path = (fs::path(out_dir) / "checkpoint.pt").string();
  const std::string metrics_path = (fs::path(out_dir) / "metrics.csv").string();

  std::optional<RLCheckpoint> ck;
  std::optional<VaeCheckpoint> vck;
  M2VAE vae(M2VAEOptions({{"x", 1}}));
  GaussianNaiveBayes gnb;
  envs::ClassBelief belief;
  if (resume) {
    ck = RLCheckpoint::read(ckpt_path);
    vae = ck->make_vae();
    gnb = ck->classifier();
    belief = ck->class_belief();
  } else {
    if (vae_checkpoint.empty()) throw Error("train: no M2VAE given (--vae runs/env-vae/checkpoint.pt)");
    vck = VaeCheckpoint::read(vae_checkpoint);
    vae = vck->make_model();
  }
  torch::manual_seed(cfg.seed);
  envs::PerceivedEnv env(cfg.env, vae, cfg.num_envs);  // checks the VAE against the world
  if (vck) {
    belief = fit_class_belief(vae, *vck);
    gnb = belief.by_subset().back();
  }
  if (belief.defined()) env.set_class_belief(belief);
  const int E = env.num_envs(), K = env.num_robots(), A = env.num_actions();
  agents::DQNAgent agent(make_agent_options(cfg, env.state_dim(), A, vae->num_modalities()));
  const auto replay_options = agents::ReplayOptions(cfg.replay_capacity, env.state_dim(), A)
                                  .prioritized(cfg.prioritized)
                                  .alpha(cfg.per_alpha)
                                  .beta_start(cfg.per_beta_start)
                                  .beta_end(cfg.per_beta_end)
                                  .beta_steps(std::max<int64_t>(1, cfg.rounds * E * env.max_steps() * cfg.updates_per_step))
                                  .n_step(cfg.n_step)
                                  .gamma(cfg.gamma);
  agents::ReplayBuffer replay(replay_options);
  int64_t start_round = 0;
  if (ck) {
    ck->restore_agent(agent);
    ck->restore_replay(replay);
    start_round = ck->round();
    fmt::print(stderr, "train: resuming {} after round {}\n", ckpt_path, start_round);
  }
  write_file_atomic((fs::path(out_dir) / "config.yaml").string(), cfg.resolved_yaml);

  const std::vector<std::string> columns{
      "round",         "episodes",          "transitions",      "updates",         "epsilon",
      "seconds",       "steps_per_second",  "train_return",     "train_observations", "train_path_length",
      "loss",          "mean_q",            "mean_abs_td",      "eval_return",     "eval_accuracy",
      "eval_path_length", "eval_observations", "eval_mia_accuracy"};
  if (resume) keep_csv_rows_up_to(metrics_path, start_round);  // rows the checkpoint has seen
  CsvWriter csv(metrics_path, columns, resume && fs::exists(metrics_path));

  envs::PerceivedEnv eval_env(cfg.env, vae, static_cast<int>(std::min<int64_t>(cfg.evaluate_envs, cfg.eval_episodes)));
  if (belief.defined()) eval_env.set_class_belief(belief);
  std::vector<agents::NStepAccumulator> accumulators;
  for (int r = 0; r < E * K; ++r) accumulators.emplace_back(replay_options);

  fmt::print(stderr,
             "train: {} rounds of {} worlds ({} robots, {} PoIs, state {}, {} actions), replay {}, {} threads\n",
             cfg.rounds, E, K, env.num_objects(), env.state_dim(), A, cfg.replay_capacity, cfg.threads);
  Progress progress("train", cfg.rounds, "round", "steps");
  Series train_return{"train return", {}, {}}, eval_return{"eval return (greedy)", {}, {}}, loss_curve{"loss", {}, {}};
  Series eval_acc{"PoI accuracy", {}, {}}, eval_mia{"most-informative actions", {}, {}}, eval_path{"path length / 10 m", {}, {}};
  int64_t transitions = replay.size();
  for (int64_t round = start_round; round < cfg.rounds; ++round) {
    std::vector<uint64_t> seeds(E);
    for (int e = 0; e < E; ++e) seeds[e] = train_seed(cfg.seed, round, e, E);
    env.reset_all(seeds);
    double loss_sum = 0, q_sum = 0, td_sum = 0;
    int64_t n_updates = 0, steps = 0;
    const auto round_start = std::chrono::steady_clock::now();
    while (true) {
      const auto b = env.batch();
      auto rows = b.active.nonzero().flatten();
      if (rows.numel() == 0) break;
      auto input = policy_input(b, rows);
      auto a = agent.act(input);
      auto actions = torch::full({E * K}, A - 1, torch::kLong);
      actions.index_put_({rows}, a);
      auto res = env.step(actions);
      ++steps;
      const auto& nb = env.batch();
      agents::Transitions t;
      t.state = input.state;
      t.head = input.head;
      t.action = a;
      t.reward = cfg.env.team_reward() == envs::TeamReward::individual
                     ? res.robot_reward.index_select(0, rows)
                     : res.team_reward.index_select(0, torch::div(rows, K, "floor"));
      auto done = res.robot_done.index_select(0, rows);
      t.next_state = nb.state.index_select(0, rows);
      t.next_mask = nb.mask.index_select(0, rows) & done.logical_not().unsqueeze(1);
      t.done = done.to(torch::kFloat);
      if (cfg.slot_permutations > 0)  // augmented copies go to the replay, not into the counts
        replay.add(permuted_copies(env, t, cfg.slot_permutations,
                                   envs::Rng::derive_seed(cfg.seed, static_cast<uint64_t>(round * 4096 + steps))));
      if (cfg.n_step == 1) {
        replay.add(t);
        transitions += rows.numel();
      } else {
        std::vector<agents::Transitions> ready;
        const auto rows_cpu = rows.accessor<int64_t, 1>();
        for (int64_t j = 0; j < rows.numel(); ++j) {
          auto out = accumulators[rows_cpu[j]].push(t.index_select(torch::tensor({j})));
          if (out.size() > 0) ready.push_back(out);
        }
        auto batch = agents::cat(ready);
        if (batch.size() > 0) {
          replay.add(batch);
          transitions += batch.size();
        }
      }
      if (replay.size() >= std::max<int64_t>(cfg.learning_starts, cfg.batch_size))
        for (int64_t u = 0; u < cfg.updates_per_step; ++u) {
          agents::DQNUpdate upd;
          try {
            upd = agent.train_step(replay);
          } catch (const Error& e) {
            throw Error(fmt::format("train: round {}: {}; stopped, the last good checkpoint {} is kept", round + 1,
                                    e.what(), fs::exists(ckpt_path) ? ckpt_path : std::string("(none yet)")));
          }
          loss_sum += upd.loss;
          q_sum += upd.mean_q;
          td_sum += upd.mean_abs_td;
          ++n_updates;
        }
    }
    double ret = 0, obs = 0, path = 0;
    for (int e = 0; e < E; ++e) {
      ret += env.stats(e).team_return / E;
      obs += static_cast<double>(env.stats(e).observations) / E;
      path += env.stats(e).path_length / E;
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - round_start).count();
    std::map<std::string, double> row{{"round", static_cast<double>(round + 1)},
                                      {"episodes", static_cast<double>((round + 1) * E)},
                                      {"transitions", static_cast<double>(transitions)},
                                      {"updates", static_cast<double>(agent.updates())},
                                      {"epsilon", agent.epsilon()},
                                      {"seconds", seconds},
                                      {"steps_per_second", steps * E / std::max(seconds, 1e-9)},
                                      {"train_return", ret},
                                      {"train_observations", obs},
                                      {"train_path_length", path}};
    if (n_updates > 0) {
      row["loss"] = loss_sum / n_updates;
      row["mean_q"] = q_sum / n_updates;
      row["mean_abs_td"] = td_sum / n_updates;
      loss_curve.x.push_back(transitions);
      loss_curve.y.push_back(row["loss"]);
    }
    train_return.x.push_back(transitions);
    train_return.y.push_back(ret);
    std::vector<std::pair<std::string, double>> fields{{"eps", agent.epsilon()}, {"return", ret}};
    if ((round + 1) % cfg.eval_every == 0 || round + 1 == cfg.rounds) {
      agents::DQNPolicy greedy(agent.online());
      EvaluationOptions eo;
      eo.episodes = cfg.eval_episodes;
      eo.seed = cfg.evaluate_seed;
      eo.mia_ratio = cfg.mia_ratio;
      eo.mia_threshold = cfg.mia_threshold;
      auto ev = evaluate_policy(eval_env, greedy, gnb, eo);
      row["eval_return"] = ev.team_return.mean;
      row["eval_accuracy"] = ev.accuracy.mean;
      row["eval_path_length"] = ev.path_length.mean;
      row["eval_observations"] = ev.observations.mean;
      row["eval_mia_accuracy"] = ev.mia_accuracy;
      eval_return.x.push_back(transitions), eval_return.y.push_back(ev.team_return.mean);
      eval_acc.x.push_back(transitions), eval_acc.y.push_back(ev.accuracy.mean);
      eval_mia.x.push_back(transitions), eval_mia.y.push_back(ev.mia_accuracy);
      eval_path.x.push_back(transitions), eval_path.y.push_back(ev.path_length.mean / 10.0);
      fields.emplace_back("eval_return", ev.team_return.mean);
      fields.emplace_back("eval_acc", ev.accuracy.mean);
      fields.emplace_back("eval_mia", ev.mia_accuracy);
      plot_lines({train_return, eval_return}, "team return per episode", "transitions",
                 (fs::path(out_dir) / "return.png").string());
      plot_lines({loss_curve}, "DQN Huber loss", "transitions", (fs::path(out_dir) / "loss.png").string());
      plot_lines({eval_acc, eval_mia, eval_path}, "greedy evaluation", "transitions",
                 (fs::path(out_dir) / "evaluation.png").string());
    }
    if (n_updates > 0) fields.emplace_back("loss", row["loss"]);
    csv.write_row(row);
    progress.update(round + 1, steps * E, fields);
    if ((round + 1) % cfg.checkpoint_every == 0 || round + 1 == cfg.rounds)
      save_rl_checkpoint(ckpt_path, cfg.resolved_yaml, vae, gnb, agent, &replay, round + 1, &belief);
  }
  export_policy(agent.online(), (fs::path(out_dir) / "policy.pt").string(), vae->modality_names());
  fmt::print(stderr, "train: done in {}; {}\n",
             format_duration(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()), out_dir);
}

std::string run_evaluate(const std::string& checkpoint, const std::vector<std::string>& policies, int64_t episodes,
                         const std::string& out_dir, const std::string& decisions_out) {
  auto ck = RLCheckpoint::read(checkpoint);
  Config c = Config::parse(ck.config_yaml(), checkpoint + " (its config)");
  auto cfg = read_rl_config(c);
  torch::set_num_threads(cfg.threads);
  for (const auto& p : policies)
    if (p != "dqn" && p != "random" && p != "nearest" && p != "sweep" && p != "oracle" && p != "greedy" &&
        p != "clairvoyant")
      throw Error("evaluate: unknown policy '" + p +
                  "' (known: dqn, random, nearest, sweep, oracle, greedy, clairvoyant)");
  auto vae = ck.make_vae();
  auto gnb = ck.classifier();
  envs::PerceivedEnv env(cfg.env, vae, cfg.evaluate_envs);
  if (auto belief = ck.class_belief(); belief.defined()) env.set_class_belief(belief);
  agents::DQNAgent agent(make_agent_options(cfg, env.state_dim(), env.num_actions(), vae->num_modalities()));
  ck.restore_agent(agent);
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) throw Error(fmt::format("{}: cannot create the folder: {}", out_dir, ec.message()));
  EvaluationOptions eo;
  eo.episodes = episodes > 0 ? episodes : cfg.evaluate_episodes;
  eo.seed = cfg.evaluate_seed;
  eo.mia_ratio = cfg.mia_ratio;
  eo.mia_threshold = cfg.mia_threshold;
  std::vector<PolicyEvaluation> results;
  for (const auto& name : policies) {
    std::unique_ptr<agents::Policy> policy;
    if (name == "dqn") policy = std::make_unique<agents::DQNPolicy>(agent.online());
    if (name == "random") policy = std::make_unique<agents::RandomPolicy>(cfg.seed + 17);
    if (name == "nearest") policy = std::make_unique<agents::NearestPolicy>();
    if (name == "sweep") policy = std::make_unique<agents::SweepPolicy>();
    if (name == "oracle") policy = std::make_unique<agents::OraclePolicy>(cfg.mia_threshold, cfg.env.travel_cost());
    if (name == "clairvoyant") policy = std::make_unique<agents::ClairvoyantPolicy>();
    if (name == "greedy") policy = std::make_unique<agents::GreedyPolicy>(cfg.mia_threshold, cfg.env.travel_cost());
    const auto t0 = std::chrono::steady_clock::now();
    std::map<std::string, std::vector<torch::Tensor>> decisions;
    const bool record = name == "dqn" && !decisions_out.empty();
    results.push_back(evaluate_policy(env, *policy, gnb, eo, record ? &decisions : nullptr));
    fmt::print(stderr, "evaluate: {} on {} episodes in {:.1f} s\n", name, eo.episodes,
               std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    if (record) {
      data::Dataset ds;
      for (const auto& [key, parts] : decisions) {
        if (key == "label") {
          ds.labels = torch::cat(parts);
        } else {
          ds.modalities.push_back(key);
          ds.inputs[key] = torch::cat(parts).to(torch::kFloat).contiguous();
        }
      }
      data::save_dataset(ds, decisions_out);
    }
  }
  const auto table = evaluation_table(results);
  write_file_atomic((fs::path(out_dir) / "evaluation.json").string(), evaluation_json(results, cfg).dump() + "\n");
  write_file_atomic((fs::path(out_dir) / "evaluation.md").string(),
                    fmt::format("Evaluation of {} on {} episodes (seeds from {}), mean ± sd over episodes.\n\n{}",
                                checkpoint, eo.episodes, eo.seed, table));
  return table;
}

}  // namespace m2as::trainers
