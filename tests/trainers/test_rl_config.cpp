// Tests of trainers/src/rl_config.cpp on the shipped configs: the active-sensing world is the world
// the M²VAE was pretrained on (configs/env.yaml), and configs/active_sensing.yaml reads without
// unknown keys.
#include <gtest/gtest.h>

#include <string>

#include "m2as/trainers/config.h"
#include "m2as/trainers/env_config.h"
#include "m2as/trainers/rl_config.h"
#include "test_util.h"

using namespace m2as;
using namespace m2as::trainers;

TEST(Configs, ActiveSensingWorldEqualsTheEnvWorld) {
  // The DQN's world must be the one its M²VAE was pretrained on.
  auto env = Config::load(m2as::testing::env_config_path());
  auto rl = Config::load(std::string(M2AS_SOURCE_DIR) + "/configs/active_sensing.yaml");
  read_world_options(env, "world");
  read_world_options(rl, "world");
  EXPECT_EQ(env.resolved_yaml(), rl.resolved_yaml());
  EXPECT_NE(env.resolved_yaml().find("standoff"), std::string::npos);
  // And the shipped config reads without unknown keys.
  auto full = Config::load(std::string(M2AS_SOURCE_DIR) + "/configs/active_sensing.yaml");
  EXPECT_NO_THROW(read_rl_config(full));
}
