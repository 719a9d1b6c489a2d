// `m2as train`: rounds of the rollout with an exploring agent, its transitions stored and learnt
// from after every joint step (docs/design.md#dqn).
#include "m2as/trainers/train.h"

#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <optional>

#include "m2as/agents/n_step.h"
#include "m2as/agents/policy_registry.h"
#include "m2as/core/atomic_file.h"
#include "m2as/core/enum_names.h"
#include "m2as/core/error.h"
#include "m2as/core/interrupt.h"
#include "m2as/core/random.h"
#include "m2as/trainers/checkpoint.h"
#include "m2as/trainers/class_belief_fit.h"
#include "m2as/trainers/distributed.h"
#include "m2as/trainers/export_policy.h"
#include "m2as/trainers/plot.h"
#include "m2as/trainers/policy_evaluation.h"
#include "m2as/trainers/report.h"
#include "m2as/trainers/rl_checkpoint.h"
#include "m2as/trainers/rollout.h"
#include "m2as/trainers/slot_permutation.h"

namespace fs = std::filesystem;

namespace m2as::trainers {
namespace {

uint64_t train_seed(uint64_t seed, int64_t round, int e, int E) {
  // Below 10^9: evaluation seeds start there and are never used in training.
  return derive_seed(seed, static_cast<uint64_t>(round * E + e)) % 1000000000ull;
}

// Rank r of a distributed run plays worlds r · E … r · E + E − 1 of the W · E of every round, so
// the ranks' seeds are disjoint and one process plays today's seeds.

// Observer: stores every joint step's transitions (1-step, n-step, slot-permuted copies) and
// runs the updates that follow it.
//
// In a distributed run the ranks learn in lockstep (docs/design.md#distributed): every joint step
// is one global step at which all ranks agree (one small allreduce) whether each replay is ready
// and whether any rank still plays; a rank whose worlds are done keeps taking part in the updates
// (on its own replay) until every rank's are. ε's clock counts every rank's decisions.
class Learner : public RolloutObserver {
 public:
  Learner(const RLConfig& cfg, agents::DQNAgent& agent, agents::ReplayBuffer& replay, const std::string& ckpt_path,
          int num_rows, ProcessGroup& group)
      : cfg_(cfg), agent_(agent), replay_(replay), ckpt_path_(ckpt_path), group_(group) {
    for (int r = 0; r < num_rows; ++r) accumulators_.emplace_back(replay.options());
    synced_decisions_ = agent.decisions();
  }

  // After this rank's rollout: the updates of the global steps at which other ranks still play.
  void finish_round() {
    while (sync(false)) learn();
  }

  void start_round(int64_t round) {
    round_ = round;
    loss_sum_ = q_sum_ = td_sum_ = reward_loss_sum_ = grad_norm_sum_ = 0;
    updates_ = steps_ = 0;
  }

  void on_step(const envs::PerceivedEnv& env, const RolloutStep& s) override {
    steps_ = s.step;
    const int K = env.num_robots();
    const auto& rows = s.rows;
    const auto& res = s.result;
    const auto& next = env.batch();
    agents::Transitions t;
    t.state = s.decision.input.state;
    t.head = s.decision.input.head;
    t.action = s.actions;
    t.reward = cfg_.env.team_reward() == envs::TeamReward::kIndividual
                   ? res.robot_reward.index_select(0, rows)
                   : res.team_reward.index_select(0, torch::div(rows, K, "floor"));
    auto done = res.robot_done.index_select(0, rows);
    t.next_state = next.state.index_select(0, rows);
    t.next_mask = next.mask.index_select(0, rows) & done.logical_not().unsqueeze(1);
    t.done = done.to(torch::kFloat);
    if (cfg_.replay.candidate_rewards()) {  // the reward head's targets (read_rl_config checks the env makes them)
      t.candidate_reward = res.candidate_reward.index_select(0, rows);
      t.candidate_valid = res.candidate_valid.index_select(0, rows);
    }
    if (cfg_.train.slot_permutations() > 0)  // augmented copies go to the replay, not into the counts
      replay_.add(permuted_copies(env, t, cfg_.train.slot_permutations(),
                                  derive_seed(cfg_.seed, static_cast<uint64_t>(round_ * 4096 + s.step))));
    if (cfg_.replay.n_step() == 1) {
      replay_.add(t);
      transitions_ += rows.numel();
    } else {
      std::vector<agents::Transitions> ready;
      const auto rows_cpu = rows.accessor<int64_t, 1>();
      for (int64_t j = 0; j < rows.numel(); ++j) {
        auto out = accumulators_[rows_cpu[j]].push(t.index_select(torch::tensor({j})));
        if (out.size() > 0) ready.push_back(out);
      }
      auto batch = agents::cat(ready);
      if (batch.size() > 0) {
        replay_.add(batch);
        transitions_ += batch.size();
      }
    }
    if (sync(true)) learn();
  }

  int64_t transitions_ = 0, updates_ = 0, steps_ = 0;
  double loss_sum_ = 0, q_sum_ = 0, td_sum_ = 0, reward_loss_sum_ = 0, grad_norm_sum_ = 0;

 private:
  // One global step: whether to learn now. Single process: when the replay is ready.
  bool sync(bool playing) {
    const bool ready = replay_.size() >= std::max<int64_t>(cfg_.train.learning_starts(), cfg_.agent.batch_size());
    if (!group_.distributed()) return playing && ready;
    auto v = torch::tensor(
        {playing ? 1.0 : 0.0, ready ? 1.0 : 0.0, static_cast<double>(agent_.decisions() - synced_decisions_)},
        torch::kDouble);
    group_.allreduce_sum({v});
    synced_decisions_ += static_cast<int64_t>(v[2].item<double>());
    agent_.set_decisions(synced_decisions_);
    return v[0].item<double>() > 0 && v[1].item<double>() == group_.world_size();
  }

  void learn() {
    for (int64_t u = 0; u < cfg_.train.updates_per_step(); ++u) {
      agents::DQNUpdate upd;
      try {
        upd = agent_.train_step(replay_);
      } catch (const Error& e) {
        throw Error(fmt::format("train: round {}: {}; stopped, the last good checkpoint {} is kept", round_ + 1,
                                e.what(), fs::exists(ckpt_path_) ? ckpt_path_ : std::string("(none yet)")));
      }
      loss_sum_ += upd.loss;
      q_sum_ += upd.mean_q;
      td_sum_ += upd.mean_abs_td;
      reward_loss_sum_ += upd.reward_loss;
      grad_norm_sum_ += upd.grad_norm;
      ++updates_;
    }
  }

  const RLConfig& cfg_;
  agents::DQNAgent& agent_;
  agents::ReplayBuffer& replay_;
  const std::string& ckpt_path_;
  std::vector<agents::NStepAccumulator> accumulators_;
  ProcessGroup& group_;
  int64_t round_ = 0;
  int64_t synced_decisions_ = 0;
};

// The best greedy evaluation return in a run's metrics.csv (rows up to a resumed round), and its
// round; round 0 when there is none.
std::pair<int64_t, double> best_evaluation(const std::string& metrics_path) {
  const auto columns = read_csv_columns(metrics_path);
  std::pair<int64_t, double> best{0, -std::numeric_limits<double>::infinity()};
  if (!columns.count("round") || !columns.count("eval_return")) return best;
  const auto &rounds = columns.at("round"), &returns = columns.at("eval_return");
  for (size_t i = 0; i < rounds.size() && i < returns.size(); ++i)
    if (std::isfinite(rounds[i]) && std::isfinite(returns[i]) && returns[i] > best.second)
      best = {static_cast<int64_t>(rounds[i]), returns[i]};
  return best;
}

// A centred moving average over `window` points (fewer at the ends) and the sd of the points in
// each window: the smoothed training curve of return.png and its band.
Series smoothed(const std::string& name, const std::vector<double>& x, const std::vector<double>& y, size_t window) {
  Series s{name, {}, {}, {}};
  const size_t n = std::min(x.size(), y.size()), half = window / 2;
  for (size_t i = 0; i < n; ++i) {
    const size_t lo = i >= half ? i - half : 0, hi = std::min(n, i + half + 1);
    double sum = 0, sq = 0;
    size_t count = 0;
    for (size_t j = lo; j < hi; ++j)
      if (std::isfinite(y[j])) sum += y[j], sq += y[j] * y[j], ++count;
    if (count == 0) continue;
    const double mean = sum / static_cast<double>(count);
    s.x.push_back(x[i]);
    s.y.push_back(mean);
    s.sd.push_back(count > 1 ? std::sqrt(std::max(0.0, (sq - count * mean * mean) / static_cast<double>(count - 1)))
                             : 0.0);
  }
  return s;
}

// return.png and loss.png from every row of metrics.csv (a resumed run's too): the training
// return per round, smoothed with its band, the greedy evaluations with their 95 % CI, and the
// baselines' evaluation returns on the same seeds as reference lines; every DQN loss term.
void plot_training_curves(const std::string& out_dir, const std::string& metrics_path,
                          const std::vector<std::pair<std::string, double>>& baselines, const RLConfig& cfg) {
  const auto m = read_csv_columns(metrics_path);
  const auto col = [&](const char* name) { return m.count(name) ? m.at(name) : std::vector<double>{}; };
  const auto episodes = col("episodes");
  if (episodes.empty()) return;
  const size_t window = std::max<size_t>(5, episodes.size() / 20) | 1;
  Series raw{"training return (exploring), per round", episodes, col("train_return")};
  Series smooth =
      smoothed(fmt::format("training, moving mean of {} rounds", window), episodes, col("train_return"), window);
  smooth.band = "+/- sd of the window";
  Series eval{"greedy evaluation", {}, {}, {}, "95 % CI of the mean"};
  const auto er = col("eval_return"), eci = col("eval_return_ci95");
  for (size_t i = 0; i < er.size() && i < episodes.size(); ++i)
    if (std::isfinite(er[i])) {
      eval.x.push_back(episodes[i]);
      eval.y.push_back(er[i]);
      eval.sd.push_back(i < eci.size() && std::isfinite(eci[i]) ? eci[i] : 0.0);
    }
  std::vector<Series> series{raw, smooth, eval};
  const double x0 = episodes.front(), x1 = episodes.back();
  for (const auto& [name, value] : baselines)
    series.push_back(Series{fmt::format("{} (baseline, greedy evaluation)", name), {x0, x1}, {value, value}});
  plot_line_panels(
      {LinePanel{fmt::format("team return per episode ({} reward)", enum_name(cfg.env.reward_measure())), "team return",
                 series}},
      fmt::format("evaluations on the same {} seeds from {}", cfg.train.eval_episodes(), cfg.evaluate.seed()),
      "training episodes played", (fs::path(out_dir) / "return.png").string(), 900, 520, 1);
  std::vector<LinePanel> loss;
  loss.push_back(LinePanel{"DQN loss (mean per update)", "loss", {Series{"loss", episodes, col("loss")}}});
  const auto reward_loss = col("reward_loss");
  if (std::any_of(reward_loss.begin(), reward_loss.end(), [](double v) { return std::isfinite(v) && v != 0; }))
    loss.push_back(
        LinePanel{"reward head loss (before its weight)", "loss", {Series{"reward", episodes, reward_loss}}});
  loss.push_back(LinePanel{"mean |TD error|", "|TD error|", {Series{"|TD|", episodes, col("mean_abs_td")}}});
  loss.push_back(LinePanel{"mean Q of the batch", "Q", {Series{"Q", episodes, col("mean_q")}}});
  loss.push_back(
      LinePanel{"gradient norm (before clipping)", "norm", {Series{"grad norm", episodes, col("grad_norm")}}});
  plot_line_panels(loss, "DQN training, every loss term (mean over the round's updates)", "training episodes played",
                   (fs::path(out_dir) / "loss.png").string(), 420, 280, 3);
}

}  // namespace

const std::vector<std::string>& train_resume_keys() {
  static const std::vector<std::string> keys{"threads", "train.rounds", "train.eval_every", "train.checkpoint_every",
                                             "distributed."};
  return keys;
}

void run_train(const RLConfig& cfg, const std::string& vae_checkpoint, const std::string& out_dir,
               const RunFolderOptions& folder) {
  const bool resume = folder.resume();
  torch::set_num_threads(cfg.threads);
  ProcessGroup group = ProcessGroup::join(cfg.distributed);
  // Before any work, on the main rank (the one that holds the folder), its verdict on every rank:
  // never over another run by accident.
  read_on_main(group, [&] {
    check_run_folder(out_dir, folder, "train");
    return std::string();
  });
  const bool main = group.is_main();
  const int W = group.world_size();
  const auto t0 = std::chrono::steady_clock::now();
  const std::string ckpt_path = (fs::path(out_dir) / "checkpoint.pt").string();
  const std::string metrics_path = (fs::path(out_dir) / "metrics.csv").string();

  std::optional<RLCheckpoint> ck;
  std::optional<VaeCheckpoint> vck;
  torch_modules::M2VAE vae{nullptr};
  torch_modules::GaussianNaiveBayes gnb;
  envs::ClassBelief belief;
  if (resume) {
    // The main rank reads the file; every rank restores the networks, and its own replay and generator.
    // The latest checkpoint, or the previous one when the latest is damaged (trainers/checkpoint.h).
    ResumeCheckpoint picked = pick_resume_checkpoint(
        group, ckpt_path, [](const std::string& b, const std::string& n) { RLCheckpoint::from_bytes(b, n); });
    ck = RLCheckpoint::from_bytes(std::move(picked.bytes), picked.path);
    check_resume_config(picked.path, ck->config_yaml(), cfg.resolved_yaml, train_resume_keys());
    if (ck->world_size() != W)
      throw Error(
          fmt::format("{}: written by a run of {} process(es), each with its own replay and worlds; resume "
                      "it with WORLD_SIZE={} (this run has {})",
                      ckpt_path, ck->world_size(), ck->world_size(), W));
    vae = ck->make_vae();
    gnb = ck->classifier();
    belief = ck->class_belief();
  } else {
    if (vae_checkpoint.empty()) throw Error("train: no M2VAE given (--vae runs/env-vae/checkpoint.pt)");
    vck = VaeCheckpoint::read(vae_checkpoint);
    vae = vck->make_model();
  }
  torch::manual_seed(cfg.seed);
  if (vck) {
    try {  // the M2VAE against the world, before the slow fit
      envs::PerceivedEnv check(cfg.env, vae, 1);
    } catch (const Error& e) {
      throw Error(fmt::format("{}: this M2VAE does not fit the config's world: {}", vae_checkpoint, e.what()));
    }
    belief = fit_class_belief(vae, *vck);
    gnb = belief.by_subset().back();
  }
  envs::PerceivedEnv env = make_perceived_env(cfg, vae, belief, cfg.num_envs);
  const int E = env.num_envs(), K = env.num_robots(), A = env.num_actions();
  agents::DQNAgent agent(cfg.agent_options(vae));
  agents::ReplayBuffer replay(cfg.replay_options(env));
  // Rank r > 0 explores and samples its replay with its own stream (rank 0 keeps the seed's).
  if (group.rank() > 0) agent.generator().set_current_seed(derive_seed(cfg.seed, 0x72616e6bull + group.rank()));
  int64_t start_round = 0;
  if (ck) {
    ck->restore_agent(agent);
    ck->restore_rank(group.rank(), agent, replay);
    start_round = ck->round();
    // Every round played: nothing to do when the run's outputs are there; when a kill came between
    // the last checkpoint and them, they are made again below (the final evaluation is replayed).
    const bool outputs =
        read_on_main(group, [&] {
          return fs::exists(fs::path(out_dir) / "policy.pt") && fs::exists(fs::path(out_dir) / "summary.json")
                     ? std::string("1")
                     : std::string("0");
        }) == "1";
    if (start_round >= cfg.train.rounds() && outputs) {
      fmt::print(stderr, "{}train: {} has played all {} rounds; nothing to do (raise train.rounds to go on)\n",
                 group.tag(), ckpt_path, start_round);
      return;
    }
    fmt::print(stderr, "{}train: resuming {} after round {}\n", group.tag(), ckpt_path, start_round);
  }
  if (group.distributed()) {  // one network on every rank: rank 0's, with gradients averaged every update
    auto networks = agent.online()->parameters();
    for (const auto& p : agent.target()->parameters()) networks.push_back(p);
    group.broadcast(networks);
    agent.set_gradient_hook([&group](const std::vector<torch::Tensor>& grads) { group.allreduce_mean(grads); });
  }
  // The run folder only now that every input has been read and checked: a refused command writes
  // nothing. The inputs are hashed first, so that --force can neither remove nor change them.
  nlohmann::json provenance;
  if (main) {
    auto inputs = folder.inputs();
    if (!resume) inputs.push_back({"vae", vae_checkpoint});
    provenance = run_provenance(inputs, cfg.threads);
    if (folder.force()) clear_run_folder(out_dir, inputs);
  }
  prepare_run_folder(group, out_dir, ckpt_path);
  const std::string best_path = (fs::path(out_dir) / "checkpoint.best.pt").string();

  const std::vector<std::string> columns{"round",
                                         "episodes",
                                         "transitions",
                                         "updates",
                                         "epsilon",
                                         "seconds",
                                         "seconds_worlds",
                                         "seconds_acting",
                                         "seconds_env",
                                         "seconds_learning",
                                         "seconds_evaluation",
                                         "steps_per_second",
                                         "train_return",
                                         "train_observations",
                                         "train_path_length",
                                         "loss",
                                         "reward_loss",
                                         "grad_norm",
                                         "mean_q",
                                         "mean_abs_td",
                                         "eval_return",
                                         "eval_return_ci95",
                                         "eval_accuracy",
                                         "eval_path_length",
                                         "eval_observations",
                                         "eval_mia_accuracy",
                                         "eval_mia_reward"};
  std::optional<CsvWriter> csv;  // the main rank writes the run folder
  if (main) {
    if (resume) keep_csv_rows_up_to(metrics_path, start_round);  // rows the checkpoint has seen
    csv.emplace(metrics_path, columns, resume && fs::exists(metrics_path));
    // After the metrics file opened: a resume it refuses (another header) leaves these as they were.
    write_file_atomic((fs::path(out_dir) / "config.yaml").string(), cfg.resolved_yaml);
    write_run_provenance(out_dir, provenance, resume);
  }

  envs::PerceivedEnv eval_env = make_perceived_env(
      cfg, vae, belief, static_cast<int>(std::min<int64_t>(cfg.evaluate.num_envs(), cfg.train.eval_episodes())));
  // Every evaluation plays the same seeds: their worlds are built once (about 1.1 MB each).
  eval_env.keep_worlds(static_cast<size_t>(cfg.train.eval_episodes()));
  fmt::print(
      stderr, "{}train: {} rounds of {} worlds ({} robots, {} PoIs, state {}, {} actions), replay {}, {} threads{}\n",
      group.tag(), cfg.train.rounds(), E, K, env.num_objects(), env.state_dim(), A, cfg.replay.capacity(), cfg.threads,
      group.distributed() ? fmt::format(" per process; {} processes, {} worlds a round", W, W * E) : "");
  // Training's greedy evaluations: train.eval_episodes on the fixed seeds, without the privileged
  // gains (not reported in training, and most of an evaluation's time) and without the estimator
  // check (its precision is measured by m2as evaluate).
  auto train_eval = cfg.evaluate;
  train_eval.episodes(cfg.train.eval_episodes()).privileged_gains(false).gain_check(false);
  // The baselines that need no network, once on the evaluation seeds: return.png's reference lines.
  std::vector<std::pair<std::string, double>> baseline_returns;
  {
    const auto eo = EvaluationOptions(train_eval).decision_metrics(false);
    const auto context = agents::PolicyContext().seed(cfg.seed).travel_cost(cfg.env.travel_cost());
    for (const char* name : {"random", "nearest", "sweep"}) {
      auto policy = agents::make_policy(name, context);
      baseline_returns.emplace_back(name, evaluate_policy(eval_env, *policy, gnb, eo).team_return.mean);
    }
  }
  // The best evaluation so far, as metrics.csv holds it (so that a resumed run decides as an
  // uninterrupted one); a best checkpoint of a round after the resumed one was written by the
  // process that died, and goes (the rounds are played again).
  auto [best_round, best_return] = resume ? best_evaluation(metrics_path) : std::pair<int64_t, double>{0, -INFINITY};
  if (main && resume && fs::exists(best_path)) {
    int64_t written = std::numeric_limits<int64_t>::max();
    try {
      written = RLCheckpoint::read(best_path).round();
    } catch (const Error& e) {
      fmt::print(stderr, "train: {}\n", e.what());
    }
    if (written > start_round) {
      fs::remove(best_path);
      fmt::print(stderr, "train: removed {}: not of a round up to {}, where this run resumes\n", best_path,
                 start_round);
    }
  }
  std::optional<PolicyEvaluation> last_eval;
  int64_t last_eval_round = 0;
  Progress progress("train", cfg.train.rounds(), "round", "steps");
  Series eval_return{"greedy", {}, {}};
  Series eval_acc{"greedy", {}, {}}, eval_mia{"greedy", {}, {}}, eval_path{"greedy", {}, {}};
  Learner learner(cfg, agent, replay, ckpt_path, E * K, group);
  learner.transitions_ = replay.size();
  agents::ExploringPolicy exploring(agent);
  const auto since = [](std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
  };
  // A round's seconds run from the previous round's row to this one's: the rollout, the
  // evaluation, the plots and the previous round's checkpoint, so that the column sums to the run.
  auto round_start = std::chrono::steady_clock::now();
  RolloutTimes run_times;
  double run_eval_seconds = 0;
  for (int64_t round = start_round; round < cfg.train.rounds(); ++round) {
    std::vector<uint64_t> seeds(E);
    for (int e = 0; e < E; ++e) seeds[e] = train_seed(cfg.seed, round, group.rank() * E + e, W * E);
    learner.start_round(round);
    RolloutTimes times;
    play(env, exploring, seeds, E, {&learner}, &times);
    const auto learn_start = std::chrono::steady_clock::now();
    learner.finish_round();
    times.observers += since(learn_start);
    double ret = 0, obs = 0, path = 0;
    for (int e = 0; e < E; ++e) {
      ret += env.stats(e).team_return;
      obs += static_cast<double>(env.stats(e).observations);
      path += env.stats(e).path_length;
    }
    // The round over every rank's worlds (a single process: its own).
    auto totals = torch::tensor(
        {ret, obs, path, static_cast<double>(learner.steps_ * E), static_cast<double>(learner.transitions_),
         learner.loss_sum_, learner.q_sum_, learner.td_sum_, learner.reward_loss_sum_, learner.grad_norm_sum_},
        torch::kDouble);
    group.allreduce_sum({totals});
    if (cfg.distributed.check_parameters())
      group.check_equal(agent.online()->parameters(), fmt::format("the online network after round {}", round + 1));
    const auto total = [&](int i) { return totals[i].item<double>(); };
    ret = total(0) / (W * E), obs = total(1) / (W * E), path = total(2) / (W * E);
    const int64_t row_steps = static_cast<int64_t>(total(3)), n_updates = learner.updates_;
    const int64_t transitions = static_cast<int64_t>(total(4));
    const double update_rows = static_cast<double>(std::max<int64_t>(n_updates, 1) * W);
    std::map<std::string, double> row{{"round", static_cast<double>(round + 1)},
                                      {"episodes", static_cast<double>((round + 1) * E * W)},
                                      {"transitions", static_cast<double>(transitions)},
                                      {"updates", static_cast<double>(agent.updates())},
                                      {"epsilon", agent.epsilon()},
                                      {"seconds_worlds", times.worlds},
                                      {"seconds_acting", times.decide},
                                      {"seconds_env", times.env_step},
                                      {"seconds_learning", times.observers},
                                      {"train_return", ret},
                                      {"train_observations", obs},
                                      {"train_path_length", path}};
    if (n_updates > 0) {
      row["loss"] = total(5) / update_rows;
      row["mean_q"] = total(6) / update_rows;
      row["mean_abs_td"] = total(7) / update_rows;
      row["reward_loss"] = total(8) / update_rows;
      row["grad_norm"] = total(9) / update_rows;
    }
    std::vector<std::pair<std::string, double>> fields{{"eps", agent.epsilon()}, {"return", ret}};
    const auto eval_start = std::chrono::steady_clock::now();
    // Every rank evaluates the same network on the same seeds, so that none waits for another
    // past the collectives' timeout; the main rank writes.
    if ((round + 1) % cfg.train.eval_every() == 0 || round + 1 == cfg.train.rounds()) {
      agents::DQNPolicy greedy(agent.online());
      const auto& eo = train_eval;
      auto ev = evaluate_policy(eval_env, greedy, gnb, eo);
      row["eval_return"] = ev.team_return.mean;
      row["eval_return_ci95"] = ev.team_return.ci95;
      row["eval_accuracy"] = ev.accuracy.mean;
      row["eval_path_length"] = ev.path_length.mean;
      row["eval_observations"] = ev.observations.mean;
      row["eval_mia_accuracy"] = ev.mia_accuracy;
      row["eval_mia_reward"] = ev.mia_reward;
      auto add = [&](Series& series, double y, double sd) {
        series.x.push_back(static_cast<double>(transitions));
        series.y.push_back(y);
        if (sd >= 0) series.sd.push_back(sd);
      };
      add(eval_return, ev.team_return.mean, ev.team_return.sd);
      add(eval_acc, ev.accuracy.mean, ev.accuracy.sd);
      add(eval_mia, ev.mia_accuracy, -1);
      add(eval_path, ev.path_length.mean, ev.path_length.sd);
      fields.emplace_back("eval_return", ev.team_return.mean);
      fields.emplace_back("eval_acc", ev.accuracy.mean);
      fields.emplace_back("eval_mia", ev.mia_accuracy);
      const auto eval_title =
          fmt::format("greedy evaluation on {} episodes (mean +/- sd over episodes)", eo.episodes());
      last_eval = ev;
      last_eval_round = round + 1;
      // checkpoint.best.pt: this round's agent, without the replay (compared as metrics.csv keeps it)
      if (const double value = csv_rounded(ev.team_return.mean); value > best_return) {
        best_return = value;
        best_round = round + 1;
        if (main)
          save_rl_checkpoint(best_path, cfg.resolved_yaml, vae, gnb, agent, nullptr, round + 1, &belief, {},
                             /*keep_previous=*/false);
      }
      if (main) {
        plot_line_panels({LinePanel{"PoI classification accuracy", "accuracy (share of PoIs)", {eval_acc}, 0.0, 1.0},
                          LinePanel{"most-informative actions", "share of decisions", {eval_mia}, 0.0, 1.0},
                          LinePanel{"path length per episode", "path length (m)", {eval_path}},
                          LinePanel{"team return per episode", "team return", {eval_return}}},
                         eval_title, "transitions stored", (fs::path(out_dir) / "evaluation.png").string());
      }
    }
    if (n_updates > 0) fields.emplace_back("loss", row["loss"]);
    row["seconds_evaluation"] = since(eval_start);
    const double seconds = since(round_start);
    row["seconds"] = seconds;
    row["steps_per_second"] = static_cast<double>(row_steps) / std::max(seconds, 1e-9);
    run_times += times;
    run_eval_seconds += row["seconds_evaluation"];
    if (main) {
      csv->write_row(row);
      if (row.count("eval_return")) plot_training_curves(out_dir, metrics_path, baseline_returns, cfg);
    }
    round_start = std::chrono::steady_clock::now();
    if (main) progress.update(round + 1, row_steps, fields);
    const auto save_checkpoint = [&] {
      // Ranks r > 0 hand their replay and generator to the main rank, which writes one file.
      std::vector<std::string> parts;
      if (group.distributed()) {
        parts = group.gather_bytes(main ? std::string() : rank_part_bytes(agent, replay));
        if (main) parts.erase(parts.begin());
      }
      if (main) save_rl_checkpoint(ckpt_path, cfg.resolved_yaml, vae, gnb, agent, &replay, round + 1, &belief, parts);
    };
    const bool saved = (round + 1) % cfg.train.checkpoint_every() == 0 || round + 1 == cfg.train.rounds();
    if (saved) save_checkpoint();
    // SIGINT / SIGTERM: stop here, with a checkpoint of this round (core/interrupt.h).
    if (const int sig = agreed_interrupt(group); sig != 0 && round + 1 < cfg.train.rounds()) {
      if (!saved) save_checkpoint();
      throw Interrupted(sig, fmt::format("train: stopped by {} after round {} of {}; {} holds that round: run the "
                                         "same command with --resume (not --force) to continue",
                                         signal_name(sig), round + 1, cfg.train.rounds(), ckpt_path));
    }
  }
  if (!last_eval && start_round >= cfg.train.rounds()) {  // a finished run without its outputs
    agents::DQNPolicy greedy(agent.online());
    last_eval = evaluate_policy(eval_env, greedy, gnb, train_eval);
    last_eval_round = start_round;
  }
  if (!main) {
    fmt::print(stderr, "{}train: done; rank 0 writes {}\n", group.tag(), out_dir);
    return;
  }
  export_policy(agent.online(), (fs::path(out_dir) / "policy.pt").string(), vae->modality_names());
  const double run_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  nlohmann::json summary;
  summary["rounds"] = cfg.train.rounds();
  summary["episodes"] = cfg.train.rounds() * E * W;
  summary["seconds"] = run_seconds;
  summary["threads"] = cfg.threads;
  summary["processes"] = W;
  summary["seed"] = cfg.seed;
  summary["best"] = {{"round", best_round},
                     {"eval_return", best_round > 0 ? nlohmann::json(best_return) : nullptr},
                     {"checkpoint", best_round > 0 ? "checkpoint.best.pt" : ""}};
  if (last_eval) {
    const auto& ev = *last_eval;
    const auto stat = stat_json;
    summary["final_evaluation"] = {{"round", last_eval_round},
                                   {"episodes", ev.episodes},
                                   {"seed", cfg.evaluate.seed()},
                                   {"team_return", stat(ev.team_return)},
                                   {"accuracy", stat(ev.accuracy)},
                                   {"path_length", stat(ev.path_length)},
                                   {"observations", stat(ev.observations)},
                                   {"most_informative_action_accuracy", ev.mia_accuracy}};
  }
  nlohmann::json baselines = nlohmann::json::object();
  for (const auto& [name, value] : baseline_returns) baselines[name] = {{"team_return", value}};
  summary["baselines"] = baselines;
  write_file_atomic((fs::path(out_dir) / "summary.json").string(), summary.dump(2) + "\n");
  const double total = run_times.total() + run_eval_seconds;
  const auto share = [&](double part) {
    return fmt::format("{:.1f} s ({:.0f} %)", part, 100 * part / std::max(total, 1e-9));
  };
  fmt::print(stderr, "train: time of the rounds: worlds {}, acting {}, environment {}, learning {}, evaluation {}\n",
             share(run_times.worlds), share(run_times.decide), share(run_times.env_step), share(run_times.observers),
             share(run_eval_seconds));
  if (last_eval) {
    const auto& ev = *last_eval;
    std::string vs;
    for (const auto& [name, value] : baseline_returns) vs += fmt::format(", {} {:.3f}", name, value);
    fmt::print(stderr,
               "train: final evaluation (round {}, {} episodes from seed {}): team return {:.3f} (95 % CI {:.3f} to "
               "{:.3f}; baselines{}), PoI accuracy {:.3f}, path {:.2f} m, most-informative {:.3f}\n",
               last_eval_round, ev.episodes, cfg.evaluate.seed(), ev.team_return.mean,
               ev.team_return.mean - ev.team_return.ci95, ev.team_return.mean + ev.team_return.ci95, vs,
               ev.accuracy.mean, ev.path_length.mean, ev.mia_accuracy);
  }
  if (best_round > 0)
    fmt::print(stderr, "train: best evaluation return {:.3f} in round {}: {}\n", best_return, best_round, best_path);
  fmt::print(stderr, "train: done in {}; {}\n", format_duration(run_seconds), out_dir);
}

}  // namespace m2as::trainers
