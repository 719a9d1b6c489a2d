// Tests of trainers/rl/src/render_episode.cpp, `m2as render-episode` (docs/design.md#rendering on the perceived
// environment of docs/design.md#perceived-environment): the frames and the CSV log of one greedy episode of a
// tiny checkpoint built here, every baseline, its errors, and determinism.
#include <gtest/gtest.h>
#include <torch/torch.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <utility>

#include "envs/perceived/perceived_env_util.h"
#include "m2as/agents/policy.h"
#include "m2as/core/error.h"
#include "m2as/trainers/evaluation/rollout.h"
#include "m2as/trainers/rl/render_episode.h"
#include "m2as/trainers/rl/rl_checkpoint.h"
#include "m2as/trainers/rl/rl_config.h"
#include "m2as/trainers/run/config.h"
#include "test_util.h"

namespace fs = std::filesystem;
using namespace m2as;
using namespace m2as::trainers;

using m2as::testing::error_of;
using m2as::testing::fresh_dir;
using m2as::testing::read_text;

namespace {

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream s(text);
  for (std::string line; std::getline(s, line);) out.push_back(line);
  return out;
}

const char* kConfig =
    "seed: 3\n"
    "threads: 1\n"
    "world:\n"
    "  objects: {count: 3}\n"
    "  generator: {width: 5, height: 5}\n"
    "env: {num_envs: 1, candidates: 4, oracle_samples: 4}\n"
    "agent: {trunk_hidden: [16], head_hidden: [8]}\n";

RLConfig tiny_config(const std::vector<std::string>& sets = {}) {
  Config c = Config::parse(kConfig, "tiny.yaml");
  for (const auto& set : sets) c.apply_override(set);
  return read_rl_config(c);
}

// A checkpoint with an untrained VAE and agent and a classifier fit on random 2-D points of 4
// classes: everything render-episode reads. Made once per process (the tests only read it).
struct TinyCheckpoint {
  std::string path;
  TrainedRun run;
  const RLConfig& config = run.config;
  const std::unique_ptr<agents::DQNAgent>& agent = run.agent;

  explicit TinyCheckpoint(const fs::path& dir, const std::vector<std::string>& sets = {})
      : path((dir / "checkpoint.pt").string()) {
    run.config = tiny_config(sets);
    run.vae = m2as::testing::env_vae();
    run.agent = std::make_unique<agents::DQNAgent>(run.config.agent_options(run.vae));
    torch::manual_seed(1);
    run.classifier.fit(torch::randn({200, 2}), torch::arange(200) % 4, 4);
    save_rl_checkpoint(path, run);
  }
};

const TinyCheckpoint& tiny_checkpoint() {
  static const TinyCheckpoint ck(fresh_dir("render_episode_checkpoint"));
  return ck;
}

// The same episode played without rendering: its steps and observations.
envs::EpisodeStats replay_greedy(const TinyCheckpoint& ck, uint64_t seed) {
  torch::NoGradGuard no_grad;
  envs::PerceivedEnv env(ck.config.env, RLCheckpoint::read(ck.path).make_vae(), 1);
  agents::DQNPolicy policy(ck.agent->online());
  env.reset(0, seed);
  while (!env.done(0)) {
    const auto& b = env.batch();
    auto rows = b.active.nonzero().flatten();
    if (rows.numel() == 0) break;
    auto actions = torch::full({env.num_robots()}, env.num_candidates(), torch::kLong);
    actions.index_put_({rows},
                       policy.act(agents::PolicyInput{b.state.index_select(0, rows), b.head.index_select(0, rows),
                                                      b.mask.index_select(0, rows)}));
    env.step(actions);
  }
  return env.stats(0);
}

constexpr uint64_t kSeed = 5;

}  // namespace

TEST(RenderEpisode, WritesOneFramePerStepAndOneCsvRowPerObservation) {
  const auto dir = fresh_dir("frames");
  const TinyCheckpoint& ck = tiny_checkpoint();
  const auto out = dir / "episode";
  render_episode(ck.path, kSeed, out.string(), RenderEpisodeOptions().width(600).progress(false));

  const auto expected = replay_greedy(ck, kSeed);
  const int T = expected.steps;
  ASSERT_GE(T, 1);
  ASSERT_GE(expected.observations, 1) << "pick a seed whose greedy episode observes something";
  cv::Size size;
  for (int t = 0; t <= T; ++t) {
    char name[32];
    std::snprintf(name, sizeof name, "frame_%03d.png", t);
    const auto p = out / name;
    ASSERT_TRUE(fs::exists(p)) << p;
    EXPECT_GT(fs::file_size(p), 0u);
    const cv::Mat img = cv::imread(p.string(), cv::IMREAD_COLOR);
    ASSERT_FALSE(img.empty()) << p << " is not a readable PNG";
    EXPECT_EQ(img.cols, 600);
    if (t == 0) size = img.size();
    EXPECT_EQ(img.size(), size) << "every frame has the first one's size";
  }
  char after[32];
  std::snprintf(after, sizeof after, "frame_%03d.png", T + 1);
  EXPECT_FALSE(fs::exists(out / after));
  EXPECT_FALSE(fs::exists(out / "episode.csv.tmp"));

  const auto rows = lines_of(read_text(out / "episode.csv"));
  ASSERT_FALSE(rows.empty());
  EXPECT_EQ(rows[0], "step,robot,modality,action,object,true_class,distance,kl,robot_reward,team_reward,turn");
  double path = 0;
  int observed = 0;
  for (size_t i = 1; i < rows.size(); ++i) {
    std::stringstream s(rows[i]);
    std::vector<std::string> f;
    for (std::string cell; std::getline(s, cell, ',');) f.push_back(cell);
    ASSERT_EQ(f.size(), 11u) << rows[i];
    EXPECT_EQ(f[10], "0") << "the robots decide at once: " << rows[i];
    EXPECT_GE(std::stoi(f[0]), 1);
    EXPECT_LE(std::stoi(f[0]), T);
    const int k = std::stoi(f[1]);
    EXPECT_EQ(f[2], std::vector<std::string>({"camera", "lidar", "proximity"})[k]) << rows[i];
    if (f[3] == "NOP") {  // a robot that chose NOP: no PoI, no distance, no reward
      EXPECT_TRUE(f[4].empty() && f[5].empty()) << rows[i];
      EXPECT_EQ(std::stod(f[8]), 0.0) << rows[i];
      continue;
    }
    ASSERT_EQ(f[3], "observe") << rows[i];
    ++observed;
    EXPECT_GE(std::stoi(f[4]), 0);
    EXPECT_LT(std::stoi(f[4]), 3);
    EXPECT_GE(std::stoi(f[5]), 0);  // the PoI's true class
    EXPECT_GE(std::stod(f[7]), 0.0);
    EXPECT_TRUE(std::isfinite(std::stod(f[8]))) << rows[i];
    path += std::stod(f[6]);
  }
  EXPECT_EQ(observed, expected.observations);
  EXPECT_NEAR(path, expected.path_length, 1e-6);
  if (fs::exists(out / "episode.avi")) EXPECT_GT(fs::file_size(out / "episode.avi"), 0u);
}

TEST(RenderEpisode, SameSeedGivesTheSameEpisode) {
  const auto dir = fresh_dir("determinism");
  const TinyCheckpoint& ck = tiny_checkpoint();
  const auto opts = RenderEpisodeOptions().width(400).video(false).progress(false);
  render_episode(ck.path, kSeed, (dir / "a").string(), opts);
  render_episode(ck.path, kSeed, (dir / "b").string(), opts);
  EXPECT_EQ(read_text(dir / "a" / "episode.csv"), read_text(dir / "b" / "episode.csv"));
  EXPECT_EQ(read_text(dir / "a" / "frame_001.png"), read_text(dir / "b" / "frame_001.png"));
  EXPECT_FALSE(fs::exists(dir / "a" / "episode.avi"));
}

TEST(RenderEpisode, EveryBaselinePlays) {
  const auto dir = fresh_dir("baselines");
  const TinyCheckpoint& ck = tiny_checkpoint();
  for (const std::string policy :
       {"nearest", "sweep", "tour", "random", "oracle", "greedy", "greedy_stop", "clairvoyant"}) {
    const auto out = dir / policy;
    render_episode(ck.path, kSeed, out.string(),
                   RenderEpisodeOptions().policy(policy).width(400).video(false).progress(false));
    EXPECT_TRUE(fs::exists(out / "frame_000.png")) << policy;
    EXPECT_TRUE(fs::exists(out / "frame_001.png")) << policy;
    // sweep and tour: every robot sees every PoI, so 3 × 3 observations.
    if (policy == "sweep" || policy == "tour") {
      const auto rows = lines_of(read_text(out / "episode.csv"));
      EXPECT_EQ(std::count_if(rows.begin(), rows.end(),
                              [](const std::string& r) { return r.find(",observe,") != std::string::npos; }),
                9);
    }
  }
}

// env.decide_in_turn (docs/design.md#in-turn): every step's deciding robots are numbered 1, 2, … in robot order.
TEST(RenderEpisode, InTurnRowsNameEachRobotsPlaceInTheStepsOrder) {
  const auto dir = fresh_dir("in_turn");
  const TinyCheckpoint ck(dir, {"env.decide_in_turn=true"});
  render_episode(ck.path, kSeed, (dir / "out").string(),
                 RenderEpisodeOptions().width(400).video(false).progress(false));
  const auto rows = lines_of(read_text(dir / "out" / "episode.csv"));
  ASSERT_GT(rows.size(), 1u);
  std::map<int, std::vector<std::pair<int, int>>> by_step;  // step → (robot, turn)
  for (size_t i = 1; i < rows.size(); ++i) {
    std::stringstream s(rows[i]);
    std::vector<std::string> f;
    for (std::string cell; std::getline(s, cell, ',');) f.push_back(cell);
    ASSERT_EQ(f.size(), 11u) << rows[i];
    by_step[std::stoi(f[0])].emplace_back(std::stoi(f[1]), std::stoi(f[10]));
  }
  for (auto& [step, decided] : by_step) {
    std::sort(decided.begin(), decided.end());
    for (size_t j = 0; j < decided.size(); ++j)
      EXPECT_EQ(decided[j].second, static_cast<int>(j) + 1) << "step " << step;
  }
  EXPECT_EQ(by_step.at(1).size(), 3u);  // at the first step all three robots decide
}

TEST(RenderEpisode, ErrorsNameThePathOrThePolicy) {
  const auto dir = fresh_dir("errors");
  const auto missing = (dir / "no_such_checkpoint.pt").string();
  auto msg = error_of([&] { render_episode(missing, 1, (dir / "out").string()); });
  EXPECT_NE(msg.find(missing), std::string::npos) << msg;

  const TinyCheckpoint& ck = tiny_checkpoint();
  const auto file = dir / "a_file";
  std::ofstream(file) << "x";
  msg = error_of([&] { render_episode(ck.path, 1, file.string()); });
  EXPECT_NE(msg.find(file.string()), std::string::npos) << msg;

  msg = error_of([&] { render_episode(ck.path, 1, (dir / "out").string(), RenderEpisodeOptions().policy("greedyy")); });
  EXPECT_NE(msg.find("'greedyy'"), std::string::npos) << msg;
}

TEST(RenderEpisode, SetOverridesChangeTheWorldAndRefuseTrainingKeys) {
  const auto dir = fresh_dir("frames_set");
  const TinyCheckpoint& ck = tiny_checkpoint();
  // A horizon of one joint step: frame_000 (the start) and frame_001, nothing after.
  render_episode(ck.path, kSeed, (dir / "short").string(),
                 RenderEpisodeOptions().width(600).progress(false).video(false).sets({"env.max_steps=1"}));
  EXPECT_TRUE(fs::exists(dir / "short" / "frame_001.png"));
  EXPECT_FALSE(fs::exists(dir / "short" / "frame_002.png"));
  EXPECT_THROW(render_episode(ck.path, kSeed, (dir / "bad").string(),
                              RenderEpisodeOptions().progress(false).video(false).sets({"replay.capacity=10"})),
               Error);
  fs::remove_all(dir);
}
