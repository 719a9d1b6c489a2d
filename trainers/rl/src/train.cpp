// `m2as train` (docs/design.md#dqn): rounds in which every world plays one exploring episode
// whose transitions the Learner stores and learns from, a greedy evaluation on the evaluation
// seeds every few rounds, and the run folder of docs/design.md#run-folders around them.
#include "m2as/trainers/rl/train.h"

#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <limits>
#include <optional>

#include "m2as/agents/policy_registry.h"
#include "m2as/core/error.h"
#include "m2as/core/random.h"
#include "m2as/trainers/evaluation/episode_seeds.h"
#include "m2as/trainers/evaluation/policy_evaluation.h"
#include "m2as/trainers/rl/curiosity_probe.h"
#include "m2as/trainers/rl/learner.h"
#include "m2as/trainers/rl/policy_export.h"
#include "m2as/trainers/rl/rl_checkpoint.h"
#include "m2as/trainers/rl/round_metrics.h"
#include "m2as/trainers/rl/training_plots.h"
#include "m2as/trainers/run/run_session.h"
#include "m2as/trainers/vae/class_belief_fit.h"
#include "m2as/trainers/vae/vae_checkpoint.h"

namespace fs = std::filesystem;

namespace m2as::trainers {
namespace {

// A new run: untrained_run with a new agent, whose weights come from the seed.
TrainedRun new_run(const RLConfig& cfg, const std::string& vae_checkpoint) {
  auto run = untrained_run(cfg, vae_checkpoint, [&] { torch::manual_seed(cfg.seed); });
  run.agent = std::make_unique<agents::DQNAgent>(cfg.agent_options(run.vae));
  if (cfg.curiosity.icm()) run.curiosity = std::make_unique<agents::Curiosity>(cfg.curiosity_options(run.vae));
  return run;
}

// --resume: the checkpoint picked (the latest, or the previous one), of a run of the same config
// but for the resume keys and of as many processes, rebuilt with this config.
TrainedRun resumed_run(RunSession& session, const RLConfig& cfg, std::optional<RLCheckpoint>& ck) {
  ResumeCheckpoint picked =
      session.pick_checkpoint([](const std::string& b, const std::string& n) { RLCheckpoint::from_bytes(b, n); });
  ck = RLCheckpoint::from_bytes(std::move(picked.bytes), picked.path);
  session.check_resumed_config(picked, stored_config_as_read_now(ck->config_yaml(), picked.path), cfg.resolved_yaml);
  const int W = session.group().world_size();
  if (ck->world_size() != W)
    throw Error(
        fmt::format("{}: written by a run of {} process(es), each with its own replay and worlds; resume "
                    "it with WORLD_SIZE={} (this run has {})",
                    session.path(RunFile::kCheckpoint), ck->world_size(), ck->world_size(), W));
  torch::manual_seed(cfg.seed);
  return ck->restore(cfg);
}

// Every round played and the outputs there: nothing to do. (When a kill came between the last
// checkpoint and the outputs, they are made again: the final evaluation is replayed.)
bool finished_before(RunSession& session, const TrainedRun& run) {
  if (run.round < run.config.train.rounds()) return false;
  const bool outputs =
      read_on_main(session.group(), [&] {
        return fs::exists(session.path(RunFile::kPolicy)) && fs::exists(session.path(RunFile::kSummary))
                   ? std::string("1")
                   : std::string("0");
      }) == "1";
  if (outputs)
    fmt::print(stderr, "{}train: {} has played all {} rounds; nothing to do (raise train.rounds to go on)\n",
               session.group().tag(), session.path(RunFile::kCheckpoint), run.round);
  return outputs;
}

// One network (and ICM) on every rank: rank 0's, with gradients averaged every update.
void share_network(ProcessGroup& group, agents::DQNAgent& agent, agents::Curiosity* curiosity) {
  if (!group.distributed()) return;
  auto networks = agent.online()->parameters();
  for (const auto& p : agent.target()->parameters()) networks.push_back(p);
  if (curiosity)
    for (const auto& p : curiosity->module()->parameters()) networks.push_back(p);
  {
    torch::NoGradGuard no_grad;
    group.broadcast(networks);
  }
  agent.set_gradient_hook([&group](const std::vector<torch::Tensor>& grads) { group.allreduce_mean(grads); });
  if (curiosity)
    curiosity->set_gradient_hook([&group](const std::vector<torch::Tensor>& grads) { group.allreduce_mean(grads); });
}

// Training's greedy evaluations: train.eval_episodes on the fixed seeds, without the privileged
// gains (not reported in training, and most of an evaluation's time) and without the estimator
// check (its precision is measured by m2as evaluate).
EvaluationOptions training_evaluation(const RLConfig& cfg) {
  auto eo = cfg.evaluate;
  return eo.episodes(cfg.train.eval_episodes()).privileged_gains(false).gain_check(false);
}

// The baselines that need no network, once on the evaluation seeds: return.png's reference lines.
std::vector<std::pair<std::string, double>> baseline_returns(envs::PerceivedEnv& eval_env, const TrainedRun& run,
                                                             const EvaluationOptions& eo) {
  std::vector<std::pair<std::string, double>> returns;
  const auto context = agents::PolicyContext().seed(run.config.seed).travel_cost(run.config.env.travel_cost());
  for (const char* name : {"random", "nearest", "sweep"}) {
    auto policy = agents::make_policy(name, context);
    returns.emplace_back(
        name, evaluate_policy(eval_env, *policy, run.classifier, EvaluationOptions(eo).decision_metrics(false))
                  .team_return.mean);
  }
  return returns;
}

// checkpoint.best.pt: the agent of the round with the best greedy evaluation return, compared as
// metrics.csv keeps it, so that a resumed run decides as an uninterrupted one.
class BestCheckpoint {
 public:
  // A resumed run starts from the best of metrics.csv up to the resumed round; a best checkpoint
  // of a later round was written by the process that died, and goes (the rounds are played again).
  BestCheckpoint(RunSession& session, int64_t resumed_at)
      : session_(session), path_(session.path(RunFile::kBestCheckpoint)) {
    if (!session.resuming()) return;
    for (const auto& [round, value] : read_csv_column_by_row(session.path(RunFile::kMetrics), "eval_return"))
      if (std::isfinite(value) && value > return_) round_ = round, return_ = value;
    if (!session.is_main() || !fs::exists(path_)) return;
    int64_t written = std::numeric_limits<int64_t>::max();
    try {
      written = RLCheckpoint::read(path_).round();
    } catch (const Error& e) {
      fmt::print(stderr, "train: {}\n", e.what());
    }
    if (written > resumed_at) {
      fs::remove(path_);
      fmt::print(stderr, "train: removed {}: not of a round up to {}, where this run resumes\n", path_, resumed_at);
    }
  }
  // The evaluation of round `round`: written (main rank) when it is the best so far.
  void consider(double team_return, int64_t round, const TrainedRun& run) {
    const double value = csv_rounded(team_return);
    if (!(value > return_)) return;
    return_ = value, round_ = round;
    if (session_.is_main()) save_rl_checkpoint(path_, run, RLCheckpointSave().round(round).keep_previous(false));
  }
  int64_t round() const { return round_; }
  double value() const { return return_; }
  const std::string& path() const { return path_; }

 private:
  RunSession& session_;
  std::string path_;
  int64_t round_ = 0;
  double return_ = -std::numeric_limits<double>::infinity();
};

// What the rounds leave for the end of the run.
struct TrainingOutcome {
  std::optional<PolicyEvaluation> last_evaluation;
  int64_t last_evaluation_round = 0;
  RolloutTimes times;
  double evaluation_seconds = 0;
};

// The rounds of one run: play, learn, measure, evaluate, log, checkpoint.
class TrainingRounds {
 public:
  TrainingRounds(RunSession& session, TrainedRun& run, envs::PerceivedEnv& env, envs::PerceivedEnv& eval_env,
                 agents::ReplayBuffer& replay)
      : session_(session),
        run_(run),
        cfg_(run.config),
        env_(env),
        eval_env_(eval_env),
        replay_(replay),
        eval_options_(training_evaluation(cfg_)),
        baselines_(baseline_returns(eval_env, run, eval_options_)),
        best_(session, run.round),
        learner_(cfg_, *run.agent, replay, env.num_envs() * env.num_robots(), session.group(),
                 session.path(RunFile::kCheckpoint), run.curiosity.get()) {
    if (run.curiosity) {  // boredom's probe: `nearest`'s first observations on the evaluation's episodes
      probe_ = CuriosityProbeSet::collect(eval_env, cfg_, cfg_.evaluate.seed(), cfg_.train.eval_episodes());
    }
  }

  TrainingOutcome play_all() {
    session_.begin_units();
    auto round_start = std::chrono::steady_clock::now();
    for (int64_t round = run_.round; round < cfg_.train.rounds(); ++round) {
      RoundMetrics m = play_round(round);
      const auto eval_start = std::chrono::steady_clock::now();
      if ((round + 1) % cfg_.train.eval_every() == 0 || round + 1 == cfg_.train.rounds()) evaluate(round + 1, m);
      // A round's seconds run from the previous round's row to this one's: the rollout, the
      // evaluation, the plots and the previous round's checkpoint, so that the column sums to the run.
      m.seconds_evaluation = seconds_since(eval_start);
      m.seconds = seconds_since(round_start);
      m.steps_per_second = static_cast<double>(joint_steps_) / std::max(m.seconds, 1e-9);
      outcome_.times += m.times;
      outcome_.evaluation_seconds += m.seconds_evaluation;
      session_.log(m.row());
      if (m.evaluation && session_.is_main())
        plot_training_curves(session_.options().out_dir(), session_.path(RunFile::kMetrics), baselines_, cfg_);
      round_start = std::chrono::steady_clock::now();
      session_.progress(round + 1, joint_steps_, m.progress_fields());
      const bool due = (round + 1) % cfg_.train.checkpoint_every() == 0 || round + 1 == cfg_.train.rounds();
      session_.end_unit(round + 1, due, [&] { save(round + 1); });
    }
    if (!outcome_.last_evaluation && run_.round >= cfg_.train.rounds()) {  // a finished run without its outputs
      agents::DQNPolicy greedy(run_.agent->online());
      outcome_.last_evaluation = evaluate_policy(eval_env_, greedy, run_.classifier, eval_options_);
      outcome_.last_evaluation_round = run_.round;
    }
    return outcome_;
  }

  const std::vector<std::pair<std::string, double>>& baselines() const { return baselines_; }
  const BestCheckpoint& best() const { return best_; }

 private:
  // Rank r of a distributed run plays worlds r · E … r · E + E − 1 of the W · E of every round, so
  // the ranks' seeds are disjoint and one process plays today's seeds.
  RoundMetrics play_round(int64_t round) {
    ProcessGroup& group = session_.group();
    const int E = env_.num_envs(), W = group.world_size();
    std::vector<uint64_t> seeds(E);
    for (int e = 0; e < E; ++e) seeds[e] = training_episode_seed(cfg_.seed, round, group.rank() * E + e, W * E);
    learner_.start_round(round);
    RolloutTimes times;
    agents::ExploringPolicy exploring(*run_.agent);
    play(env_, exploring, seeds, E, {&learner_}, &times);
    const auto learn_start = std::chrono::steady_clock::now();
    learner_.finish_round();
    times.observers += seconds_since(learn_start);
    // The round over every rank's worlds (a single process: its own).
    const RoundTotals all =
        reduce_round_totals(group, round_totals(env_, learner_.round_sums(), learner_.transitions()));
    if (cfg_.distributed.check_parameters()) {
      group.check_equal(run_.agent->online()->parameters(),
                        fmt::format("the online network after round {}", round + 1));
      if (run_.curiosity)
        group.check_equal(run_.curiosity->module()->parameters(), fmt::format("the ICM after round {}", round + 1));
    }
    RoundMetrics m = RoundMetrics::of(all, round + 1, static_cast<int64_t>(W) * E, learner_.round_sums().updates, W);
    m.curiosity = cfg_.curiosity.icm();
    m.episodes = (round + 1) * E * W;
    m.updates = run_.agent->updates();
    m.epsilon = run_.agent->epsilon();
    m.times = times;
    joint_steps_ = static_cast<int64_t>(all.joint_steps);
    return m;
  }

  // Every rank evaluates the same network on the same seeds, so that none waits for another past
  // the collectives' timeout; the main rank writes.
  void evaluate(int64_t round, RoundMetrics& m) {
    agents::DQNPolicy greedy(run_.agent->online());
    auto ev = evaluate_policy(eval_env_, greedy, run_.classifier, eval_options_);
    m.evaluation = RoundEvaluation::of(ev);
    if (run_.curiosity) m.probe = probe_.measure(*run_.curiosity);
    curves_.add(ev, static_cast<double>(m.transitions));
    outcome_.last_evaluation = ev;
    outcome_.last_evaluation_round = round;
    best_.consider(ev.team_return.mean, round, run_);
    if (session_.is_main()) curves_.plot(session_.path(RunFile::kEvaluationPlot), eval_options_.episodes());
  }

  // Ranks r > 0 hand their replay and generator to the main rank, which writes one file.
  void save(int64_t round) {
    ProcessGroup& group = session_.group();
    std::vector<std::string> parts;
    if (group.distributed()) {
      parts = group.gather_bytes(group.is_main() ? std::string()
                                                 : rank_part_bytes(*run_.agent, replay_, run_.curiosity.get()));
      if (group.is_main()) parts.erase(parts.begin());
    }
    if (group.is_main())
      save_rl_checkpoint(session_.path(RunFile::kCheckpoint), run_,
                         RLCheckpointSave().round(round).replay(&replay_).rank_parts(parts));
  }

  RunSession& session_;
  TrainedRun& run_;
  const RLConfig& cfg_;
  envs::PerceivedEnv& env_;
  envs::PerceivedEnv& eval_env_;
  agents::ReplayBuffer& replay_;
  EvaluationOptions eval_options_;
  std::vector<std::pair<std::string, double>> baselines_;
  BestCheckpoint best_;
  Learner learner_;
  EvaluationCurves curves_;
  TrainingOutcome outcome_;
  CuriosityProbeSet probe_;
  int64_t joint_steps_ = 0;
};

// policy.pt, summary.json and the closing lines on stderr (main rank).
void finish_training(RunSession& session, const TrainedRun& run, const TrainingRounds& rounds,
                     const TrainingOutcome& outcome, int worlds_per_round) {
  const RLConfig& cfg = run.config;
  export_policy(run.agent->online(), session.path(RunFile::kPolicy), run.vae->modality_names());
  const auto& best = rounds.best();
  nlohmann::json summary;
  summary["rounds"] = cfg.train.rounds();
  summary["episodes"] = cfg.train.rounds() * worlds_per_round;
  summary["seconds"] = session.seconds();
  summary["threads"] = cfg.threads;
  summary["processes"] = session.group().world_size();
  summary["seed"] = cfg.seed;
  summary["best"] = {{"round", best.round()},
                     {"eval_return", best.round() > 0 ? nlohmann::json(best.value()) : nullptr},
                     {"checkpoint", best.round() > 0 ? run_file_name(RunFile::kBestCheckpoint) : ""}};
  if (const auto& ev = outcome.last_evaluation)
    summary["final_evaluation"] = {{"round", outcome.last_evaluation_round},
                                   {"episodes", ev->episodes},
                                   {"seed", cfg.evaluate.seed()},
                                   {"team_return", stat_json(ev->team_return)},
                                   {"accuracy", stat_json(ev->accuracy)},
                                   {"path_length", stat_json(ev->path_length)},
                                   {"observations", stat_json(ev->observations)},
                                   {"most_informative_action_accuracy", ev->mia_accuracy}};
  nlohmann::json baselines = nlohmann::json::object();
  for (const auto& [name, value] : rounds.baselines()) baselines[name] = {{"team_return", value}};
  summary["baselines"] = baselines;
  session.write_summary(summary);
  const auto& t = outcome.times;
  const double total = t.total() + outcome.evaluation_seconds;
  const auto share = [&](double part) {
    return fmt::format("{:.1f} s ({:.0f} %)", part, 100 * part / std::max(total, 1e-9));
  };
  fmt::print(stderr, "train: time of the rounds: worlds {}, acting {}, environment {}, learning {}, evaluation {}\n",
             share(t.worlds), share(t.decide), share(t.env_step), share(t.observers),
             share(outcome.evaluation_seconds));
  if (const auto& ev = outcome.last_evaluation) {
    std::string vs;
    for (const auto& [name, value] : rounds.baselines()) vs += fmt::format(", {} {:.3f}", name, value);
    fmt::print(stderr,
               "train: final evaluation (round {}, {} episodes from seed {}): team return {:.3f} (95 % CI {:.3f} to "
               "{:.3f}; baselines{}), PoI accuracy {:.3f}, path {:.2f} m, most-informative {:.3f}\n",
               outcome.last_evaluation_round, ev->episodes, cfg.evaluate.seed(), ev->team_return.mean,
               ev->team_return.mean - ev->team_return.ci95, ev->team_return.mean + ev->team_return.ci95, vs,
               ev->accuracy.mean, ev->path_length.mean, ev->mia_accuracy);
  }
  if (best.round() > 0)
    fmt::print(stderr, "train: best evaluation return {:.3f} in round {}: {}\n", best.value(), best.round(),
               best.path());
  fmt::print(stderr, "train: done in {}; {}\n", format_duration(session.seconds()), session.options().out_dir());
}

}  // namespace

const std::vector<std::string>& train_resume_keys() {
  static const std::vector<std::string> keys{"threads", "train.rounds", "train.eval_every", "train.checkpoint_every",
                                             "distributed."};
  return keys;
}

TrainedRun untrained_run(const RLConfig& cfg, const std::string& vae_checkpoint,
                         const std::function<void()>& after_model) {
  if (vae_checkpoint.empty()) throw Error("train: no M2VAE given (--vae runs/env-vae/checkpoint.pt)");
  const auto vck = VaeCheckpoint::read(vae_checkpoint);
  TrainedRun run;
  run.config = cfg;
  run.vae = vck.make_model();
  if (after_model) after_model();
  try {  // the M2VAE against the world, before the slow fit
    envs::PerceivedEnv check(cfg.env, run.vae, 1);
  } catch (const Error& e) {
    throw Error(fmt::format("{}: this M2VAE does not fit the config's world: {}", vae_checkpoint, e.what()));
  }
  auto fitted = fit_class_belief(run.vae, vck);
  run.belief = std::move(fitted.belief);
  run.classifier = std::move(fitted.joint);
  return run;
}

void run_train(const RLConfig& cfg, const std::string& vae_checkpoint, const std::string& out_dir,
               const RunFolderOptions& folder) {
  // Training's evaluation chooses the best checkpoint: it plays validation episodes, never the test block.
  if (episodes_block(cfg.evaluate.seed(), cfg.train.eval_episodes()) != "validation")
    throw Error(fmt::format(
        "train: key 'evaluate.seed': {} with {} episodes leaves the validation block [{}, {}); training chooses its "
        "best checkpoint on these episodes, so the test block is kept for reporting (docs/design.md#episode-blocks)",
        cfg.evaluate.seed(), cfg.train.eval_episodes(), kFirstValidationSeed, kFirstTestSeed));
  RunSession session(RunSessionOptions("train", out_dir)
                         .folder(folder)
                         .threads(cfg.threads)
                         .distributed(cfg.distributed)
                         .resume_keys(train_resume_keys())
                         .unit("round")
                         .total(cfg.train.rounds())
                         .item("steps"));
  ProcessGroup& group = session.group();
  std::optional<RLCheckpoint> ck;
  TrainedRun run = session.resuming() ? resumed_run(session, cfg, ck) : new_run(cfg, vae_checkpoint);
  envs::PerceivedEnv env = run.make_env(cfg.num_envs);
  agents::ReplayBuffer replay(cfg.replay_options(env));
  if (ck) {  // every rank restores its own replay and generator
    ck->restore_rank(group.rank(), *run.agent, replay, run.curiosity.get());
    if (finished_before(session, run)) return;
    fmt::print(stderr, "{}train: resuming {} after round {}\n", group.tag(), session.path(RunFile::kCheckpoint),
               run.round);
  } else if (group.rank() > 0) {  // rank r > 0 explores and samples with its own stream (rank 0 keeps the seed's)
    run.agent->generator().set_current_seed(derive_seed(cfg.seed, 0x72616e6bull + group.rank()));
    if (run.curiosity) run.curiosity->generator().set_current_seed(derive_seed(cfg.seed, 0x69636d72ull + group.rank()));
  }
  share_network(group, *run.agent, run.curiosity.get());
  session.commit(ck ? std::vector<RunInput>{} : std::vector<RunInput>{{"vae", vae_checkpoint}}, cfg.resolved_yaml,
                 RoundMetrics::header(cfg.curiosity.icm()), run.round);
  // Every evaluation plays the same seeds: their worlds are built once (about 1.1 MB each).
  envs::PerceivedEnv eval_env =
      run.make_env(static_cast<int>(std::min<int64_t>(cfg.evaluate.num_envs(), cfg.train.eval_episodes())));
  eval_env.keep_worlds(static_cast<size_t>(cfg.train.eval_episodes()));
  const int E = env.num_envs(), W = group.world_size();
  fmt::print(stderr,
             "{}train: {} rounds of {} worlds ({} robots, {} PoIs, state {}, {} actions), replay {}, {} threads{}\n",
             group.tag(), cfg.train.rounds(), E, env.num_robots(), env.num_objects(), env.state_dim(),
             env.num_actions(), cfg.replay.capacity(), cfg.threads,
             group.distributed() ? fmt::format(" per process; {} processes, {} worlds a round", W, W * E) : "");
  TrainingRounds rounds(session, run, env, eval_env, replay);
  const TrainingOutcome outcome = rounds.play_all();
  if (!session.is_main()) {
    fmt::print(stderr, "{}train: done; rank 0 writes {}\n", group.tag(), out_dir);
    return;
  }
  finish_training(session, run, rounds, outcome, E * W);
}

}  // namespace m2as::trainers
