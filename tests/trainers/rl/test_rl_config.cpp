// Tests of trainers/rl/src/rl_config.cpp on the shipped configs: the active-sensing world is the world
// the M²VAE was pretrained on (configs/env.yaml), and configs/active_sensing.yaml and
// configs/class_kl.yaml read without unknown keys and differ in their four documented choices.
#include <gtest/gtest.h>

#include <string>
#include <utility>
#include <vector>

#include "m2as/core/error.h"
#include "m2as/trainers/rl/rl_config.h"
#include "m2as/trainers/run/config.h"
#include "m2as/trainers/world/world_config.h"
#include "test_util.h"

using namespace m2as;
using namespace m2as::trainers;

TEST(Configs, ShippedRLConfigsShareTheEnvWorld) {
  // The DQN's world must be the one its M²VAE was pretrained on, for both shipped teams.
  for (const char* name : {"active_sensing.yaml", "class_kl.yaml", "team.yaml"}) {
    SCOPED_TRACE(name);
    const std::string path = std::string(M2AS_SOURCE_DIR) + "/configs/" + name;
    auto env = Config::load(m2as::testing::env_config_path());
    auto rl = Config::load(path);
    read_world_options(env, "world");
    read_world_options(rl, "world");
    EXPECT_EQ(env.resolved_yaml(), rl.resolved_yaml());
    EXPECT_NE(env.resolved_yaml().find("standoff"), std::string::npos);
    // And the shipped config reads without unknown keys.
    auto full = Config::load(path);
    EXPECT_NO_THROW(read_rl_config(full));
  }
  // The distractor world's team trains on the distractor world's M²VAE (docs/design.md#distractor).
  auto env = Config::load(std::string(M2AS_SOURCE_DIR) + "/configs/env_distractor.yaml");
  auto rl = Config::load(std::string(M2AS_SOURCE_DIR) + "/configs/team_distractor.yaml");
  const auto world = read_world_options(env, "world");
  read_world_options(rl, "world");
  EXPECT_EQ(env.resolved_yaml(), rl.resolved_yaml());
  ASSERT_EQ(world.classes().size(), 5);
  EXPECT_GT(world.classes().spread(4), 0.0);
  EXPECT_EQ(envs::identifying_modalities(world.classes(), 4), 1u);  // its colour alone
  auto full = Config::load(std::string(M2AS_SOURCE_DIR) + "/configs/team_distractor.yaml");
  EXPECT_NO_THROW(read_rl_config(full));
  // The recommended team differs from the paper's in its four documented choices.
  auto paper = Config::load(std::string(M2AS_SOURCE_DIR) + "/configs/active_sensing.yaml");
  auto recommended = Config::load(std::string(M2AS_SOURCE_DIR) + "/configs/class_kl.yaml");
  const auto a = read_rl_config(paper), b = read_rl_config(recommended);
  EXPECT_EQ(a.env.reward_measure(), envs::RewardMeasure::kLatentKl);
  EXPECT_EQ(b.env.reward_measure(), envs::RewardMeasure::kClassKl);
  EXPECT_FALSE(a.env.expected_reward());
  EXPECT_TRUE(b.env.expected_reward());
  EXPECT_EQ(a.agent.network().architecture(), torch_modules::DQNArchitecture::kConcat);
  EXPECT_EQ(b.agent.network().architecture(), torch_modules::DQNArchitecture::kEquivariant);
  EXPECT_EQ(a.replay.n_step(), 1);
  EXPECT_EQ(b.replay.n_step(), 3);
}

// The reward head reads from the configuration and is refused, naming the key and the reason,
// where its targets (every candidate's expected reward, the robot's own) do not exist; with
// n-step returns R̂ stays the first step's reward.
TEST(Configs, TheRewardHeadIsReadAndRefusedWhereItHasNoTargets) {
  const std::string path = std::string(M2AS_SOURCE_DIR) + "/configs/class_kl.yaml";
  auto ok = Config::load(path, {"agent.reward_head=true", "agent.reward_head_weight=0.5"});
  const auto r = read_rl_config(ok);
  EXPECT_TRUE(r.agent.network().reward_head());
  EXPECT_DOUBLE_EQ(r.agent.reward_head_weight(), 0.5);
  EXPECT_TRUE(r.replay.candidate_rewards());
  auto n_step = Config::load(path, {"agent.reward_head=true", "replay.n_step=3"});
  EXPECT_NO_THROW(read_rl_config(n_step));
  for (const auto& [bad, why] : std::vector<std::pair<std::string, std::string>>{
           {"agent.architecture=concat", "needs agent.architecture: equivariant"},
           {"env.expected_reward=false", "needs env.expected_reward: true"},
           {"env.team_reward=mean", "needs env.team_reward: individual"}}) {
    SCOPED_TRACE(bad);
    auto c = Config::load(path, {"agent.reward_head=true", bad});
    try {
      read_rl_config(c);
      FAIL() << "no error";
    } catch (const Error& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("'agent.reward_head'"), std::string::npos) << what;
      EXPECT_NE(what.find(why), std::string::npos) << what;
    }
  }
}

// configs/team.yaml is configs/class_kl.yaml with the three levers its comment names, and nothing else: its runs are
// those of experiments/team_test.yaml's i8_turn bit for bit.
TEST(Configs, TheRecommendedTeamIsTheClassKlTeamWithItsThreeLevers) {
  auto team = Config::load(std::string(M2AS_SOURCE_DIR) + "/configs/team.yaml");
  auto levers = Config::load(std::string(M2AS_SOURCE_DIR) + "/configs/class_kl.yaml",
                             {"env.candidates=8", "env.include_entropy=true", "env.decide_in_turn=true"});
  const auto a = read_rl_config(team), b = read_rl_config(levers);
  EXPECT_EQ(a.resolved_yaml, b.resolved_yaml);
  EXPECT_EQ(a.env.candidates(), 8);
  EXPECT_TRUE(a.env.decide_in_turn());
}

// A stored configuration written before an option existed reads now with the option's default, so that --resume and
// `m2as experiment` take the run as today's; one this version cannot read comes back as it was stored.
TEST(Configs, AStoredConfigWithoutANewerKeyReadsWithItsDefault) {
  auto c = Config::load(std::string(M2AS_SOURCE_DIR) + "/configs/class_kl.yaml");
  const auto now = read_rl_config(c).resolved_yaml;
  const std::string key = "  vdn: false\n";
  const auto at = now.find(key);
  ASSERT_NE(at, std::string::npos) << now;
  const auto older = now.substr(0, at) + now.substr(at + key.size());
  EXPECT_NE(older, now);
  EXPECT_EQ(stored_config_as_read_now(older, "old.yaml"), now);
  const std::string unreadable = now + "agent_typo: 1\n";
  EXPECT_EQ(stored_config_as_read_now(unreadable, "typo.yaml"), unreadable);
}

// curiosity.* (docs/design.md#curiosity): read onto the module's options, and refused where it cannot work.
TEST(Configs, CuriosityIsReadAndRefusedWhereItCannotWork) {
  const std::string path = std::string(M2AS_SOURCE_DIR) + "/configs/class_kl.yaml";
  auto ok = Config::load(path, {"curiosity.icm=true", "curiosity.information=false", "curiosity.input=readings",
                                "curiosity.eta=0.2", "curiosity.feature_dim=16", "curiosity.end_reward=0.1"});
  const auto r = read_rl_config(ok);
  EXPECT_TRUE(r.curiosity.icm());
  EXPECT_FALSE(r.curiosity.information());
  EXPECT_EQ(r.curiosity.input(), CuriosityInput::kReadings);
  EXPECT_DOUBLE_EQ(r.curiosity.options().icm().eta(), 0.2);
  EXPECT_EQ(r.curiosity.options().icm().feature_dim(), 16);
  EXPECT_DOUBLE_EQ(r.curiosity.end_reward(), 0.1);
  for (const auto& [sets, why] : std::vector<std::pair<std::vector<std::string>, std::string>>{
           {{"curiosity.information=false"}, "leaves only the travel cost"},
           {{"curiosity.icm=true", "curiosity.information=false", "env.team_reward=mean"},
            "needs env.team_reward: individual"},
           {{"curiosity.end_reward=1", "env.team_reward=sum"}, "needs env.team_reward: individual"},
           {{"curiosity.icm=true", "env.team_reward=sum", "agent.vdn=true"}, "not with agent.vdn"},
           {{"curiosity.icm=true", "agent.reward_head=true"}, "not with agent.reward_head"},
           {{"curiosity.input=pixels"}, "pixels"}}) {
    SCOPED_TRACE(sets.front());
    auto c = Config::load(path, sets);
    try {
      read_rl_config(c);
      FAIL() << "no error";
    } catch (const Error& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("curiosity."), std::string::npos) << what;
      EXPECT_NE(what.find(why), std::string::npos) << what;
    }
  }
}
