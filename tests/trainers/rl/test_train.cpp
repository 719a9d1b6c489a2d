// Tests of trainers/rl/src/train.cpp, `m2as train` (docs/design.md#perceived-environment, #dqn, #evaluation): a
// small training run beating `random` with a deterministic evaluation, the class-KL reward's
// belief, slot permutations, resume equality, and checkpoints that do not fit.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <torch/script.h>
#include <torch/torch.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "m2as/agents/curiosity.h"
#include "m2as/agents/dqn_agent.h"
#include "m2as/agents/replay.h"
#include "m2as/core/error.h"
#include "m2as/data/dataset.h"
#include "m2as/envs/perceived/env_data.h"
#include "m2as/trainers/rl/evaluate_run.h"
#include "m2as/trainers/rl/policy_export.h"
#include "m2as/trainers/rl/rl_checkpoint.h"
#include "m2as/trainers/rl/rl_config.h"
#include "m2as/trainers/rl/train.h"
#include "m2as/trainers/run/config.h"
#include "m2as/trainers/run/run_folder.h"
#include "m2as/trainers/vae/vae_checkpoint.h"
#include "test_util.h"
#include "trainers/process_util.h"
#include "trainers/train_util.h"

namespace fs = std::filesystem;
using namespace m2as;
using namespace m2as::trainers;
using m2as::testing::csv_rows;
using m2as::testing::fresh_dir;
using m2as::testing::kWorld;
using m2as::testing::read_text;
using m2as::testing::small_rl;
using m2as::testing::small_rl_yaml;
using m2as::testing::tiny_vae;

namespace {

// The mean of `key` for `policy` in an evaluation.json.
double json_number(const std::string& json, const std::string& policy, const std::string& key) {
  return nlohmann::json::parse(json).at("policies").at(policy).at(key).at("mean").get<double>();
}

}  // namespace

TEST(Train, SmallRunBeatsRandomAndEvaluationIsDeterministic) {
  auto dir = fresh_dir("train");
  const auto vae = tiny_vae().path;
  auto c = small_rl();
  c.apply_override("train.rounds=40");
  c.apply_override("train.eval_every=20");
  const auto started = std::chrono::steady_clock::now();
  run_train(read_rl_config(c), vae, (dir / "run").string(), false);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  for (const char* f :
       {"config.yaml", "metrics.csv", "checkpoint.pt", "policy.pt", "return.png", "loss.png", "evaluation.png"})
    EXPECT_TRUE(fs::exists(dir / "run" / f)) << f;
  // A round's seconds hold its parts, and the rounds together fit in the run's wall time.
  const auto rows = csv_rows(read_text(dir / "run" / "metrics.csv"));
  ASSERT_EQ(rows.size(), 40u);
  double seconds = 0;
  for (const auto& r : rows) {
    const double parts = r.at("seconds_worlds") + r.at("seconds_acting") + r.at("seconds_env") +
                         r.at("seconds_learning") + r.at("seconds_evaluation");
    EXPECT_GT(r.at("seconds_worlds"), 0.0);
    EXPECT_LE(parts, r.at("seconds") + 1e-6) << "round " << r.at("round");
    seconds += r.at("seconds");
  }
  EXPECT_LE(seconds, wall);
  const auto ckpt = (dir / "run" / "checkpoint.pt").string();
  const auto table =
      run_evaluate(ckpt, {"dqn", "random"}, 24, (dir / "eval").string(), (dir / "decisions.pt").string());
  const auto json = read_text(dir / "eval" / "evaluation.json");
  const double dqn = json_number(json, "dqn", "team_return"), random = json_number(json, "random", "team_return");
  EXPECT_GT(dqn, random) << table;
  // The paired differences to dqn, on the same 24 episodes, in the JSON and after the table.
  const auto paired = nlohmann::json::parse(json)["paired"];
  EXPECT_EQ(paired["reference"], "dqn");
  EXPECT_EQ(paired["policies"]["random"]["team_return"]["episodes"], 24);
  EXPECT_NEAR(paired["policies"]["random"]["team_return"]["mean"].get<double>(), dqn - random, 1e-9);
  EXPECT_NE(table.find("- dqn − random: accuracy "), std::string::npos) << table;
  // The same evaluation again gives the same file.
  run_evaluate(ckpt, {"dqn", "random"}, 24, (dir / "eval2").string(), "");
  EXPECT_EQ(json, read_text(dir / "eval2" / "evaluation.json"));
  // Every DQN decision was written in the stored data form.
  auto decisions = data::load_dataset((dir / "decisions.pt").string());
  EXPECT_EQ(decisions.inputs.at("state").size(1), 12);
  EXPECT_EQ(decisions.inputs.at("mask").size(1), 5);
  EXPECT_LE(decisions.labels.max().item<int64_t>(), 4);
  // The exported policy equals the agent's network.
  auto module = torch::jit::load((dir / "run" / "policy.pt").string());
  auto s = decisions.inputs.at("state").slice(0, 0, 16);
  auto h = decisions.inputs.at("modality").slice(0, 0, 16).squeeze(1).to(torch::kLong);
  auto ck = RLCheckpoint::read(ckpt);
  Config cc = Config::parse(ck.config_yaml(), "ck");
  auto cfg = read_rl_config(cc);
  agents::DQNAgent agent(cfg.agent_options(12, 5, 3));
  ck.restore_agent(agent);
  torch::NoGradGuard no_grad;
  EXPECT_TRUE(torch::equal(module.forward({s, h}).toTensor(), agent.online()->forward(s, h)));
  for (const char* f : {"run", "eval", "eval2", "decisions.pt"}) fs::remove_all(dir / f);
}

TEST(Train, ClassKlRunStoresItsBeliefAndTheClairvoyantIsTheCheapestFullInformation) {
  auto dir = fresh_dir("class_kl");
  const auto vae = tiny_vae().path;
  auto c = small_rl("");
  c.apply_override("env.reward_measure=class_kl");
  c.apply_override("env.candidates=4");
  c.apply_override("train.rounds=2");
  run_train(read_rl_config(c), vae, (dir / "run").string(), false);
  const auto ckpt = (dir / "run" / "checkpoint.pt").string();
  auto ck = RLCheckpoint::read(ckpt);
  const auto belief = ck.class_belief();
  ASSERT_TRUE(belief.defined());
  EXPECT_EQ(belief.num_modalities(), 3);
  // One class likelihood per modality, on its single-modality encoder's means, not the joint classifier's.
  EXPECT_FALSE(torch::equal(belief.by_modality()[0].means(), ck.classifier().means()));
  EXPECT_TRUE(torch::allclose(belief.log_prior(), ck.classifier().log_prior()));
  // The calibration of the final beliefs, per policy, in the JSON and as a reliability diagram.
  run_evaluate(ckpt, {"sweep", "clairvoyant", "greedy"}, 16, (dir / "eval").string(), "");
  const auto json = read_text(dir / "eval" / "evaluation.json");
  // 4 PoIs, 3 robots: sweep observes all 12; the clairvoyant only what identifies each class.
  EXPECT_EQ(json_number(json, "sweep", "observations"), 12.0);
  EXPECT_LT(json_number(json, "clairvoyant", "observations"), 12.0);
  EXPECT_LT(json_number(json, "clairvoyant", "path_length"), json_number(json, "sweep", "path_length"));
  EXPECT_TRUE(fs::exists(dir / "eval" / "calibration.png"));
  EXPECT_NE(json.find("\"log_loss\""), std::string::npos);
  EXPECT_NE(json.find("\"ece\""), std::string::npos);
  fs::remove_all(dir / "run");
  fs::remove_all(dir / "eval");
}

TEST(Train, SlotPermutationsAugmentTheReplayAndNeedOneStepReturns) {
  auto dir = fresh_dir("slot_perm");
  const auto vae = tiny_vae().path;
  auto c = small_rl();
  c.apply_override("train.slot_permutations=2");
  c.apply_override("train.rounds=2");
  c.apply_override("env.team_reward=individual");
  run_train(read_rl_config(c), vae, (dir / "run").string(), false);
  // Every real transition went in with two reordered copies.
  auto ck = RLCheckpoint::read((dir / "run" / "checkpoint.pt").string());
  Config cc = Config::parse(ck.config_yaml(), "ck");
  auto cfg = read_rl_config(cc);
  agents::ReplayBuffer replay(agents::ReplayOptions(cfg.replay.capacity(), 12, 5));
  ck.restore_replay(replay);
  const auto csv = read_text(dir / "run" / "metrics.csv");
  std::istringstream lines(csv);
  std::string header, row, last;
  std::getline(lines, header);
  while (std::getline(lines, row)) last = row;
  const auto transitions = std::stod(last.substr(last.find(',', last.find(',') + 1) + 1));
  EXPECT_EQ(static_cast<double>(replay.size()), 3 * transitions) << last;
  auto bad = small_rl();
  bad.apply_override("train.slot_permutations=1");
  bad.apply_override("replay.n_step=3");
  EXPECT_THROW(read_rl_config(bad), Error);
  fs::remove_all(dir / "run");
}

TEST(Train, ResumeGivesTheSameNumbersAsAnUninterruptedRun) {
  auto dir = fresh_dir("resume");
  const auto vae = tiny_vae().path;
  auto full = small_rl();
  run_train(read_rl_config(full), vae, (dir / "full").string(), false);
  auto half = small_rl();
  half.apply_override("train.rounds=2");
  run_train(read_rl_config(half), vae, (dir / "split").string(), false);
  auto rest = small_rl();
  run_train(read_rl_config(rest), vae, (dir / "split").string(), /*resume=*/true);
  auto a = RLCheckpoint::read((dir / "full" / "checkpoint.pt").string());
  auto b = RLCheckpoint::read((dir / "split" / "checkpoint.pt").string());
  EXPECT_EQ(a.round(), 4);
  EXPECT_EQ(b.round(), 4);
  Config cc = Config::parse(a.config_yaml(), "a");
  auto cfg = read_rl_config(cc);
  agents::DQNAgent x(cfg.agent_options(12, 5, 3)), y(cfg.agent_options(12, 5, 3));
  a.restore_agent(x);
  b.restore_agent(y);
  EXPECT_GT(x.updates(), 0);
  EXPECT_EQ(x.updates(), y.updates());
  for (const auto& p : x.online()->named_parameters())
    EXPECT_TRUE(torch::equal(p.value(), y.online()->named_parameters()[p.key()])) << p.key();
  // Metrics agree except the timing columns (seconds, seconds_*, steps_per_second).
  auto untimed = [](const std::string& csv) {
    auto rows = csv_rows(csv);
    for (auto& r : rows) {
      int timing = 0;
      for (auto it = r.begin(); it != r.end();) {
        const bool is_timing = it->first.rfind("seconds", 0) == 0 || it->first == "steps_per_second";
        timing += is_timing;
        it = is_timing ? r.erase(it) : std::next(it);
      }
      EXPECT_EQ(timing, 7) << "the timing columns";
    }
    return rows;
  };
  EXPECT_EQ(untimed(read_text(dir / "full" / "metrics.csv")), untimed(read_text(dir / "split" / "metrics.csv")));
  fs::remove_all(dir / "full");
  fs::remove_all(dir / "split");
}

// The curiosity module (docs/design.md#curiosity): a run that learns from the ICM's reward alone resumes bit for bit
// (ICM, its Adam and moments, windows in the replay), logs the probe's rewards at every evaluation, and its checkpoint
// evaluates as any other; the raw-readings ICM with the end reward trains too.
TEST(Train, AnIcmRunResumesExactlyLogsItsProbeAndEvaluates) {
  auto dir = fresh_dir("icm");
  const auto vae = tiny_vae().path;
  const std::vector<std::string> icm{"curiosity.icm=true", "curiosity.information=false", "env.team_reward=individual",
                                     "env.travel_cost=0.3", "replay.n_step=2"};
  auto make = [&](const std::vector<std::string>& extra) {
    auto c = small_rl();
    for (const auto& s : icm) c.apply_override(s);
    for (const auto& s : extra) c.apply_override(s);
    return read_rl_config(c);
  };
  run_train(make({}), vae, (dir / "full").string(), false);
  run_train(make({"train.rounds=2"}), vae, (dir / "split").string(), false);
  run_train(make({}), vae, (dir / "split").string(), /*resume=*/true);
  const auto a = RLCheckpoint::read((dir / "full" / "checkpoint.pt").string()).restore(make({}));
  const auto b = RLCheckpoint::read((dir / "split" / "checkpoint.pt").string()).restore(make({}));
  ASSERT_TRUE(a.curiosity && b.curiosity);
  EXPECT_GT(a.curiosity->updates(), 0);
  EXPECT_EQ(a.curiosity->updates(), b.curiosity->updates());
  EXPECT_TRUE(torch::equal(a.curiosity->moments().state(), b.curiosity->moments().state()));
  EXPECT_TRUE(torch::equal(a.curiosity->generator().get_state(), b.curiosity->generator().get_state()));
  // An evaluation's restore leaves the ICM out: it is not needed to act.
  EXPECT_FALSE(RLCheckpoint::read((dir / "full" / "checkpoint.pt").string()).restore().curiosity);
  {  // A rank r > 0 keeps its own ICM batches and reward moments in its part of a distributed run's checkpoint.
    const auto cfg = make({});
    auto env = a.make_env(2);
    agents::ReplayBuffer replay(cfg.replay_options(env));
    agents::Curiosity rank1(cfg.curiosity_options(a.vae));
    rank1.generator().set_current_seed(77);
    rank1.set_moments(torch::tensor({5.0, 0.5, 2.0}, torch::kDouble));
    const auto path = (dir / "two_ranks.pt").string();
    save_rl_checkpoint(
        path, a, RLCheckpointSave().round(4).replay(&replay).rank_parts({rank_part_bytes(*a.agent, replay, &rank1)}));
    const auto ck = RLCheckpoint::read(path);
    auto back = ck.restore(cfg);
    agents::ReplayBuffer replay_back(cfg.replay_options(env));
    ck.restore_rank(1, *back.agent, replay_back, back.curiosity.get());
    EXPECT_TRUE(torch::equal(back.curiosity->generator().get_state(), rank1.generator().get_state()));
    EXPECT_TRUE(torch::equal(back.curiosity->moments().state(), rank1.moments().state()));
    for (const auto& p : a.curiosity->module()->named_parameters())  // the ICM itself is rank 0's
      EXPECT_TRUE(torch::equal(p.value(), back.curiosity->module()->named_parameters()[p.key()])) << p.key();
  }
  for (const auto& p : a.curiosity->module()->named_parameters())
    EXPECT_TRUE(torch::equal(p.value(), b.curiosity->module()->named_parameters()[p.key()])) << p.key();
  for (const auto& p : a.agent->online()->named_parameters())
    EXPECT_TRUE(torch::equal(p.value(), b.agent->online()->named_parameters()[p.key()])) << p.key();
  const auto rows = csv_rows(read_text(dir / "full" / "metrics.csv"));
  const auto split_rows = csv_rows(read_text(dir / "split" / "metrics.csv"));
  ASSERT_EQ(rows.size(), 4u);
  for (size_t r = 0; r < rows.size(); ++r)
    for (const char* column : {"icm_loss", "intrinsic_return", "probe_icm_reward", "loss"})
      if (rows[r].count(column)) EXPECT_EQ(rows[r].at(column), split_rows[r].at(column)) << column << " " << r;
  ASSERT_TRUE(rows[1].count("probe_icm_reward"));  // evaluated every 2 rounds
  EXPECT_GT(rows[1].at("probe_icm_reward"), 0);
  EXPECT_GT(rows[1].at("probe_class_information"), 0);
  EXPECT_GT(rows[3].at("icm_loss"), 0);
  // It evaluates like any other checkpoint: the ICM is not needed for that.
  const auto table =
      run_evaluate((dir / "full" / "checkpoint.pt").string(), {"dqn", "nearest"}, 8, (dir / "eval").string(), "");
  EXPECT_NE(table.find("dqn"), std::string::npos) << table;
  // The raw-readings ICM with the extrinsic end reward.
  const auto readings = make({"curiosity.input=readings", "curiosity.end_reward=0.1", "env.reward_measure=class_kl"});
  run_train(readings, vae, (dir / "readings").string(), false);
  const auto r = RLCheckpoint::read((dir / "readings" / "checkpoint.pt").string()).restore(readings);
  ASSERT_TRUE(r.curiosity);
  EXPECT_EQ(r.curiosity->options().icm().input_dim(), 96);  // the camera's 32 × RGB, the widest reading
  fs::remove_all(dir);
}

TEST(Train, CheckpointsThatDoNotFitAreRefused) {
  auto dir = fresh_dir("bad");
  const auto vae = tiny_vae().path;
  // An M²VAE checkpoint is not a policy checkpoint.
  try {
    RLCheckpoint::read(vae);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("not an m2as active-sensing checkpoint"), std::string::npos) << e.what();
  }
  auto c = small_rl();
  c.apply_override("train.rounds=1");
  run_train(read_rl_config(c), vae, (dir / "run").string(), false);
  auto ck = RLCheckpoint::read((dir / "run" / "checkpoint.pt").string());
  // A config with another state size (I = 3) does not fit the stored agent.
  auto other = small_rl("");
  other.apply_override("env.candidates=3");
  auto cfg = read_rl_config(other);
  agents::DQNAgent agent(cfg.agent_options(3 * 2 + 3, 4, 3));
  EXPECT_THROW(ck.restore_agent(agent), Error);
  // A VAE whose modalities differ from the world's.
  torch::manual_seed(1);
  torch_modules::M2VAE wrong(
      torch_modules::M2VAEOptions({{"camera", 96}, {"lidar", 32}, {"proximity", 64}}).trunk_hidden({8}));
  torch::optim::Adam opt(wrong->parameters());
  save_vae_checkpoint((dir / "wrong.pt").string(), wrong, opt, at::make_generator<at::CPUGeneratorImpl>(1), 0,
                      "data: {dataset: env, dir: " + tiny_vae().data_dir.string() + "}\n");
  auto c2 = small_rl();
  try {
    run_train(read_rl_config(c2), (dir / "wrong.pt").string(), (dir / "run2").string(), false);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'lidar' input has size 32"), std::string::npos) << e.what();
  }
  fs::remove_all(dir / "run");
}

TEST(Train, AnEquivariantRunEvaluatesWithOverridesAndRefusesWhatItCannotServe) {
  auto dir = fresh_dir("equivariant");
  const auto vae = tiny_vae().path;
  auto c = small_rl("");
  c.apply_override("agent.architecture=equivariant");
  c.apply_override("env.expected_reward=true");
  c.apply_override("train.rounds=2");
  run_train(read_rl_config(c), vae, (dir / "run").string(), false);
  const auto ckpt = (dir / "run" / "checkpoint.pt").string();
  // Evaluated with a judge of random draws and more objects than it was trained with.
  run_evaluate(ckpt, {"dqn", "nearest"}, 8, (dir / "eval").string(), "",
               {"evaluate.gain_lattice=0", "world.objects.count=5"});
  const auto json = nlohmann::json::parse(read_text(dir / "eval" / "evaluation.json"));
  EXPECT_EQ(json.at("gain_lattice").get<int>(), 0);
  EXPECT_NE(read_text(dir / "eval" / "evaluation.md").find("--set evaluate.gain_lattice=0 world.objects.count=5"),
            std::string::npos);
  auto refused = [&](const std::vector<std::string>& sets, const std::string& words) {
    try {
      run_evaluate(ckpt, {"dqn"}, 8, (dir / "eval2").string(), "", sets);
      ADD_FAILURE() << "accepted " << sets[0];
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    }
  };
  refused({"agent.lr=0.1"}, "'agent.lr' would change what was trained");
  refused({"env.candidates=3"}, "cannot serve the changed state");
  refused({"env.candidate=3"}, "unknown key 'env.candidate'");
  // The export of an equivariant run loads and acts.
  run_export_policy(ckpt, (dir / "policy.pt").string());
  auto policy = torch::jit::load((dir / "policy.pt").string());
  auto q = policy.forward({torch::zeros({2, 12}), torch::tensor({0, 2}, torch::kLong)}).toTensor();
  EXPECT_EQ(q.sizes(), (std::vector<int64_t>{2, 5}));
  fs::remove_all(dir);
}

TEST(Train, AShortRunOfTheRecommendedClassKlTeamBeatsNearestOnTeamReturn) {
  // configs/class_kl.yaml's four choices on the small world: class-KL reward, the expected
  // reward, the equivariant network, 3-step returns (and its individual rewards and travel cost).
  auto dir = fresh_dir("class_kl_short");
  const auto vae = tiny_vae().path;
  auto c = small_rl();
  for (const char* set :
       {"env.reward_measure=class_kl", "env.expected_reward=true", "agent.architecture=equivariant", "replay.n_step=3",
        "env.team_reward=individual", "env.travel_cost=0.7", "train.rounds=40", "train.eval_every=20"})
    c.apply_override(set);
  run_train(read_rl_config(c), vae, (dir / "run").string(), false);
  const auto table = run_evaluate((dir / "run" / "checkpoint.pt").string(), {"dqn", "nearest", "random"}, 48,
                                  (dir / "eval").string(), "");
  const auto json = read_text(dir / "eval" / "evaluation.json");
  EXPECT_GT(json_number(json, "dqn", "team_return"), json_number(json, "nearest", "team_return")) << table;
  EXPECT_GT(json_number(json, "dqn", "team_return"), json_number(json, "random", "team_return")) << table;
  std::cout << table;
  fs::remove_all(dir);
}

// The credit levers (docs/design.md#difference-reward, #vdn) on the same short run: each learns a team that beats
// `random` and `nearest` on the team's return.
TEST(Train, ShortRunsWithTheDifferenceRewardAndWithVdnBeatNearest) {
  auto dir = fresh_dir("credit_short");
  const auto vae = tiny_vae().path;
  for (const auto& [name, sets] : std::vector<std::pair<std::string, std::vector<std::string>>>{
           {"difference", {"env.team_reward=difference"}}, {"vdn", {"env.team_reward=sum", "agent.vdn=true"}}}) {
    SCOPED_TRACE(name);
    auto c = small_rl();
    for (const char* set : {"env.reward_measure=class_kl", "env.expected_reward=true", "agent.architecture=equivariant",
                            "replay.n_step=3", "env.travel_cost=0.7", "train.rounds=40", "train.eval_every=20"})
      c.apply_override(set);
    for (const auto& set : sets) c.apply_override(set);
    run_train(read_rl_config(c), vae, (dir / name).string(), false);
    const auto table = run_evaluate((dir / name / "checkpoint.pt").string(), {"dqn", "nearest", "random"}, 48,
                                    (dir / (name + "_eval")).string(), "");
    const auto json = read_text(dir / (name + "_eval") / "evaluation.json");
    EXPECT_GT(json_number(json, "dqn", "team_return"), json_number(json, "nearest", "team_return")) << table;
    EXPECT_GT(json_number(json, "dqn", "team_return"), json_number(json, "random", "team_return")) << table;
    std::cout << table;
  }
  fs::remove_all(dir);
}

namespace {

// `m2as train` on two processes (RANK / WORLD_SIZE set by hand) with the small config; exit codes.
std::vector<int> train_two(const fs::path& dir, const std::string& name, const std::vector<std::string>& extra) {
  const int port = m2as::testing::free_port();
  std::vector<m2as::testing::Process> p;
  for (int r = 0; r < 2; ++r) {
    std::vector<std::string> args{M2AS_CLI, "train",         "--config", (dir / "config.yaml").string(),
                                  "--vae",  tiny_vae().path, "--out",    (dir / name).string()};
    args.insert(args.end(), extra.begin(), extra.end());
    p.push_back(m2as::testing::spawn(args, m2as::testing::rank_env(r, 2, port),
                                     (dir / fmt::format("{}_rank{}.log", name, r)).string()));
  }
  return {m2as::testing::wait_for(p[0], 300), m2as::testing::wait_for(p[1], 300)};
}

// A metrics row without its timing columns (which differ between runs).
std::map<std::string, double> without_times(std::map<std::string, double> row) {
  for (auto it = row.begin(); it != row.end();)
    it = it->first.rfind("seconds", 0) == 0 || it->first == "steps_per_second" ? row.erase(it) : std::next(it);
  return row;
}

}  // namespace

TEST(DistributedTrain, TwoRanksAgreeResumeExactlyAndTheirCheckpointEvaluates) {
  const auto dir = fresh_dir("dist_train");
  std::ofstream(dir / "config.yaml") << small_rl_yaml("distributed: {check_parameters: true, timeout_seconds: 30}\n");
  const auto log_of = [&](const std::string& name) {
    return read_text(dir / (name + "_rank0.log")) + read_text(dir / (name + "_rank1.log"));
  };
  // check_parameters: both ranks' networks are compared (bitwise) after every round.
  ASSERT_EQ(train_two(dir, "full", {}), (std::vector<int>{0, 0})) << log_of("full");
  ASSERT_EQ(train_two(dir, "resumed", {"--set", "train.rounds=2"}), (std::vector<int>{0, 0})) << log_of("resumed");
  ASSERT_EQ(train_two(dir, "resumed", {"--resume"}), (std::vector<int>{0, 0})) << log_of("resumed");
  const auto full = csv_rows(read_text(dir / "full" / "metrics.csv"));
  const auto resumed = csv_rows(read_text(dir / "resumed" / "metrics.csv"));
  ASSERT_EQ(full.size(), 4u);
  ASSERT_EQ(resumed.size(), 4u);
  for (size_t i = 0; i < full.size(); ++i)
    EXPECT_EQ(without_times(full[i]), without_times(resumed[i])) << "round " << i + 1;
  // Both ranks' worlds count: 2 × 8 per round, and the updates began.
  EXPECT_EQ(full.back().at("episodes"), 4 * 16);
  EXPECT_GT(full.back().at("updates"), 0);
  EXPECT_TRUE(full.back().count("loss"));

  const auto ck = RLCheckpoint::read((dir / "full" / "checkpoint.pt").string());
  EXPECT_EQ(ck.world_size(), 2);
  EXPECT_EQ(ck.round(), 4);
  EXPECT_EQ(std::system(fmt::format("{} evaluate --checkpoint {} --policies dqn,random --episodes 4 --out {} > {} 2>&1",
                                    M2AS_CLI, (dir / "full" / "checkpoint.pt").string(), (dir / "eval").string(),
                                    (dir / "eval.log").string())
                            .c_str()),
            0)
      << read_text(dir / "eval.log");
  EXPECT_TRUE(fs::exists(dir / "eval" / "evaluation.json"));
  // One process cannot continue what two wrote: each held its own replay.
  const auto cmd = fmt::format("{} train --config {} --out {} --resume --set train.rounds=5 > {} 2>&1", M2AS_CLI,
                               (dir / "config.yaml").string(), (dir / "full").string(), (dir / "one.log").string());
  EXPECT_NE(std::system(cmd.c_str()), 0);
  EXPECT_NE(read_text(dir / "one.log").find("written by a run of 2 process(es)"), std::string::npos)
      << read_text(dir / "one.log");
  EXPECT_NE(read_text(dir / "one.log").find("WORLD_SIZE=2"), std::string::npos);
  EXPECT_EQ(csv_rows(read_text(dir / "full" / "metrics.csv")).size(), 4u) << "the refused resume wrote nothing";
}

// `dqn` and `nearest` evaluated on 10 episodes of `best_path`: evaluation.json names the checkpoint
// and its round, and its means, sd and 95 % CI are those of the per-episode rows.
void expect_episode_rows_give_the_means(const std::string& best_path, const fs::path& eval_dir) {
  run_evaluate(best_path, {"dqn", "nearest"}, 10, eval_dir.string());
  const auto json = nlohmann::json::parse(read_text(eval_dir / "evaluation.json"));
  EXPECT_EQ(json["checkpoint"]["path"], best_path);
  EXPECT_EQ(json["checkpoint"]["round"], RLCheckpoint::read(best_path).round());
  EXPECT_EQ(json["checkpoint"]["sha256"], sha256_file(best_path));
  std::istringstream csv(read_text(eval_dir / "evaluation_episodes.csv"));
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line,
            "policy,episode,seed,team_return,accuracy,correct,objects,path_length,observations,joint_accuracy,log_loss,"
            "brier,class_information");
  std::string rest;
  while (std::getline(csv, line)) {
    const std::string policy = line.substr(0, line.find(','));  // as a number for csv_rows
    rest += (policy == "dqn" ? "0" : policy == "nearest" ? "1" : "2") + line.substr(line.find(',')) + "\n";
  }
  const auto episodes = csv_rows(
      "policy,episode,seed,team_return,accuracy,correct,objects,path_length,observations,joint_accuracy,"
      "log_loss,brier,class_information\n" +
      rest);
  ASSERT_EQ(episodes.size(), 20u);
  for (size_t p = 0; p < 2; ++p) {
    const std::string name = p == 0 ? "dqn" : "nearest";
    std::set<int64_t> seeds;
    double sum = 0, acc = 0;
    for (size_t i = 10 * p; i < 10 * p + 10; ++i) {
      EXPECT_EQ(episodes[i].at("policy"), static_cast<double>(p));
      seeds.insert(static_cast<int64_t>(episodes[i].at("seed")));
      sum += episodes[i].at("team_return");
      acc += episodes[i].at("accuracy");
      EXPECT_DOUBLE_EQ(episodes[i].at("accuracy"), episodes[i].at("correct") / episodes[i].at("objects"));
    }
    EXPECT_EQ(seeds.size(), 10u);
    EXPECT_EQ(*seeds.begin(), 1000000000);
    EXPECT_EQ(*seeds.rbegin(), 1000000009);
    const auto& stat = json["policies"][name]["team_return"];
    EXPECT_NEAR(stat["mean"].get<double>(), sum / 10, 1e-9) << name;
    EXPECT_NEAR(json["policies"][name]["accuracy"]["mean"].get<double>(), acc / 10, 1e-9) << name;
    const double half = 2.262 * stat["sd"].get<double>() / std::sqrt(10.0);  // t(0.975, 9)
    EXPECT_NEAR(stat["ci95"][1].get<double>() - stat["mean"].get<double>(), half, 1e-9) << name;
  }
}

TEST(TrainRunFolder, KeepsTheBestCheckpointRecordsWhatMadeItAndGuardsTheFolder) {
  auto dir = fresh_dir("train_folder");
  const auto vae = tiny_vae().path;
  const auto run = (dir / "run").string();
  auto c = small_rl();
  c.apply_override("train.eval_every=1");
  run_train(read_rl_config(c), vae, run, RunFolderOptions());
  const auto rows = csv_rows(read_text(dir / "run" / "metrics.csv"));
  ASSERT_EQ(rows.size(), 4u);
  int64_t best_round = 0;
  double best = -1e300;
  for (const auto& r : rows) {
    ASSERT_TRUE(r.count("eval_return") && r.count("eval_return_ci95")) << "columns";
    EXPECT_EQ(r.count("loss"), r.count("grad_norm"));  // rows with updates have every loss term
    EXPECT_GT(r.at("eval_return_ci95"), 0.0);
    if (r.at("eval_return") > best) best = r.at("eval_return"), best_round = static_cast<int64_t>(r.at("round"));
  }
  // checkpoint.best.pt: the round of the best greedy evaluation return, without the replay.
  const auto best_ck = RLCheckpoint::read((dir / "run" / "checkpoint.best.pt").string());
  EXPECT_EQ(best_ck.round(), best_round);
  EXPECT_FALSE(best_ck.has_replay());
  EXPECT_FALSE(fs::exists(dir / "run" / "checkpoint.best.previous.pt"));
  const auto summary = nlohmann::json::parse(read_text(dir / "run" / "summary.json"));
  EXPECT_EQ(summary["best"]["round"], best_round);
  EXPECT_NEAR(summary["best"]["eval_return"].get<double>(), best, 1e-6);  // the CSV keeps 8 digits
  EXPECT_EQ(summary["final_evaluation"]["round"], 4);
  EXPECT_NEAR(summary["final_evaluation"]["team_return"]["mean"].get<double>(), rows.back().at("eval_return"), 1e-6);
  for (const char* b : {"random", "nearest", "sweep"}) EXPECT_TRUE(summary["baselines"].contains(b)) << b;
  // run.json: what produced the run, with the M²VAE's checksum.
  const auto prov = nlohmann::json::parse(read_text(dir / "run" / "run.json"));
  ASSERT_EQ(prov["inputs"].size(), 1u);
  EXPECT_EQ(prov["inputs"][0]["role"], "vae");
  EXPECT_EQ(prov["inputs"][0]["sha256"], sha256_file(vae));
  EXPECT_EQ(prov["threads"], 1);
  EXPECT_TRUE(prov["m2as"].contains("commit"));

  // Another run into the same folder is refused; --force starts over; --resume keeps the config.
  const auto refused = m2as::testing::error_of([&] { run_train(read_rl_config(c), vae, run, RunFolderOptions()); });
  EXPECT_NE(refused.find("already holds a run"), std::string::npos) << refused;
  const auto before = read_text(dir / "run" / "checkpoint.pt");
  auto changed = small_rl();
  changed.apply_override("train.eval_every=1");
  changed.apply_override("seed=5");
  changed.apply_override("train.rounds=6");
  const auto diff =
      m2as::testing::error_of([&] { run_train(read_rl_config(changed), vae, run, RunFolderOptions().resume(true)); });
  EXPECT_NE(diff.find("differs from the run's in 1 key(s)"), std::string::npos) << diff;
  EXPECT_NE(diff.find("seed: 2 -> 5"), std::string::npos) << diff;
  EXPECT_TRUE(read_text(dir / "run" / "checkpoint.pt") == before);  // nothing written
  auto shorter = small_rl();
  shorter.apply_override("train.rounds=2");
  shorter.apply_override("train.eval_every=1");
  run_train(read_rl_config(shorter), vae, run, RunFolderOptions().force(true));
  EXPECT_EQ(csv_rows(read_text(dir / "run" / "metrics.csv")).size(), 2u);
  EXPECT_LE(RLCheckpoint::read((dir / "run" / "checkpoint.best.pt").string()).round(), 2);
  EXPECT_FALSE(fs::exists(dir / "run" / "checkpoint.previous.pt"));  // of the old run: removed
  // A resume of a finished run has nothing to play and leaves the run as it is.
  const auto finished = read_text(dir / "run" / "summary.json");
  run_train(read_rl_config(shorter), vae, run, RunFolderOptions().resume(true));
  EXPECT_TRUE(read_text(dir / "run" / "summary.json") == finished);

  // The evaluation's per-episode rows give its means; it names the checkpoint and round.
  expect_episode_rows_give_the_means((dir / "run" / "checkpoint.best.pt").string(), dir / "eval");
  fs::remove_all(dir);
}
