// Tests of trainers/src/rl_config.cpp on the shipped configs: the active-sensing world is the world
// the M²VAE was pretrained on (configs/env.yaml), and configs/active_sensing.yaml and
// configs/class_kl.yaml read without unknown keys and differ in their three documented choices.
#include <gtest/gtest.h>

#include <string>

#include "m2as/trainers/config.h"
#include "m2as/trainers/env_config.h"
#include "m2as/trainers/rl_config.h"
#include "test_util.h"

using namespace m2as;
using namespace m2as::trainers;

TEST(Configs, ShippedRLConfigsShareTheEnvWorld) {
  // The DQN's world must be the one its M²VAE was pretrained on, for both shipped teams.
  for (const char* name : {"active_sensing.yaml", "class_kl.yaml"}) {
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
  // The recommended team differs from the paper's in exactly its three documented choices.
  auto paper = Config::load(std::string(M2AS_SOURCE_DIR) + "/configs/active_sensing.yaml");
  auto recommended = Config::load(std::string(M2AS_SOURCE_DIR) + "/configs/class_kl.yaml");
  const auto a = read_rl_config(paper), b = read_rl_config(recommended);
  EXPECT_EQ(a.env.reward_measure(), envs::RewardMeasure::kLatentKl);
  EXPECT_EQ(b.env.reward_measure(), envs::RewardMeasure::kClassKl);
  EXPECT_FALSE(a.env.expected_reward());
  EXPECT_TRUE(b.env.expected_reward());
  EXPECT_EQ(a.agent.network().architecture(), torch_modules::DQNArchitecture::kConcat);
  EXPECT_EQ(b.agent.network().architecture(), torch_modules::DQNArchitecture::kEquivariant);
}
