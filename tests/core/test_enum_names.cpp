// Tests of core/include/m2as/core/enum_names.h, the one enum <-> name table per enum (the names in configs,
// checkpoints and messages): every name parses to the value whose name it is, in the table's order,
// and a wrong name is an m2as::Error that says where and lists the choices.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "m2as/agents/dqn_agent.h"
#include "m2as/core/enum_names.h"
#include "m2as/core/error.h"
#include "m2as/envs/perceived/perceived_env.h"
#include "m2as/envs/world/modality.h"
#include "m2as/envs/world/object_classes.h"
#include "m2as/envs/world/sensors.h"
#include "m2as/torch_modules/m2vae.h"
#include "m2as/torch_modules/multi_head_dqn.h"
#include "test_util.h"

using namespace m2as;
using m2as::testing::error_of;

namespace {

/// The table of E has exactly `names` in this order; each parses to a value named so, distinct
/// values for distinct names; anything else is refused naming `where` and every choice.
template <class E>
void expect_table(const std::vector<std::string>& names) {
  EXPECT_EQ(enum_choices<E>(), names);
  std::vector<E> values;
  for (const auto& name : names) {
    const E value = parse_enum<E>(name, "test.yaml: key 'k'");
    EXPECT_EQ(enum_name(value), name);
    for (E other : values) EXPECT_NE(other, value) << name;
    values.push_back(value);
  }
  std::string listed;
  for (const auto& name : names) listed += (listed.empty() ? "" : ", ") + name;
  for (const std::string& wrong : std::vector<std::string>{"", "?", names.front() + "x", " " + names.front()}) {
    const auto msg = error_of([&] { parse_enum<E>(wrong, "test.yaml: key 'k'"); });
    EXPECT_EQ(msg, "test.yaml: key 'k': expected one of " + listed + ", got '" + wrong + "'");
  }
}

}  // namespace

TEST(EnumNames, EveryNameRoundTripsAndAWrongOneListsTheChoices) {
  expect_table<envs::Modality>({"camera", "lidar", "proximity"});
  expect_table<torch_modules::Fusion>({"m2vae", "poe", "mopoe"});
  expect_table<agents::TargetUpdate>({"hard", "polyak"});
  expect_table<envs::TeamReward>({"mean", "sum", "individual", "difference"});
  expect_table<envs::KlDirection>({"forward", "reverse"});
  expect_table<envs::GainEstimate>({"privileged", "belief"});
  expect_table<envs::RewardMeasure>({"latent_kl", "class_kl"});
  expect_table<envs::Shape>({"round", "edgy"});
  expect_table<envs::CameraShading>({"flat", "surface_distance", "lambert"});
  expect_table<torch_modules::Likelihood>({"bernoulli", "gaussian"});
  expect_table<torch_modules::Weighting>({"derived", "uniform"});
  expect_table<torch_modules::HeadDispatch>({"select", "gather"});
  expect_table<agents::EpsilonDecay>({"linear", "exponential"});
}

TEST(EnumNames, EveryValueHasItsNameAndOthersAreQuestionMarks) {
  // Every enumerator is in its table (a new one without a name would print "?").
  for (auto m : envs::kModalities) EXPECT_NE(enum_name(m), "?");
  EXPECT_EQ(enum_name(envs::TeamReward::kIndividual), "individual");
  EXPECT_EQ(enum_name(torch_modules::Fusion::kSubsetEncoders), "m2vae");
  EXPECT_EQ(enum_name(agents::TargetUpdate::kPolyak), "polyak");
  EXPECT_EQ(enum_name(static_cast<envs::Modality>(7)), "?");
  // The modality's own parser agrees with the table.
  EXPECT_EQ(envs::parse_modality("lidar", "k"), envs::Modality::kLidar);
  EXPECT_EQ(envs::modality_name(envs::Modality::kProximity), "proximity");
}
