// Tests of envs/world/src/object_classes.cpp: the identifying modalities of the class table of
// docs/design.md#world and of tables with a twin.
#include <gtest/gtest.h>

#include "m2as/core/error.h"
#include "m2as/envs/world/object_classes.h"

using namespace m2as::envs;

TEST(ObjectClasses, IdentifyingModalitiesOfTheSpecTableAndOfATwin) {
  const auto t = default_class_table();
  EXPECT_EQ(identifying_modalities(t, 0), 1u);  // green: the camera alone
  EXPECT_EQ(identifying_modalities(t, 1), 2u);  // edgy: the lidar alone
  EXPECT_EQ(identifying_modalities(t, 2), 7u);  // red matte cylinder: all three
  EXPECT_EQ(identifying_modalities(t, 3), 4u);  // shiny: the proximity sensor alone
  auto twin = t;
  twin.classes.push_back(twin.classes[2]);
  twin.classes.back().name = "twin";
  EXPECT_EQ(identifying_modalities(twin, 2), 0u);  // nothing tells it from its twin
  auto pair = t;
  pair.classes.resize(2);                          // green matte cylinder, red matte cube
  EXPECT_EQ(identifying_modalities(pair, 0), 1u);  // colour or shape: the first, smaller bits
}

TEST(ObjectClasses, ANoisyMaterialTellsNoClassApart) {
  // docs/design.md#distractor: a blue round class whose reflectivity is drawn from [0.2, 0.9] per reading.
  auto t = default_class_table();
  t.materials["noise"] = 0.55;
  t.material_spread["noise"] = 0.35;
  t.classes.push_back({"blue noisy cylinder", "blue", Shape::kRound, "noise"});
  EXPECT_EQ(t.spread(4), 0.35);
  EXPECT_EQ(t.spread(3), 0.0);
  EXPECT_EQ(identifying_modalities(t, 4), 1u);  // its colour alone
  EXPECT_EQ(identifying_modalities(t, 0), 1u);  // green: still the camera alone
  EXPECT_EQ(identifying_modalities(t, 1), 2u);  // edgy: still the lidar alone
  EXPECT_EQ(identifying_modalities(t, 2), 7u);
  // Shiny was the proximity sensor's alone; a noisy reading may be shiny, so the camera must rule out blue.
  EXPECT_EQ(identifying_modalities(t, 3), 5u);
  EXPECT_NO_THROW(t.validate("t.yaml"));
  auto wide = t;
  wide.material_spread["noise"] = 0.5;  // [0.05, 1.05]
  EXPECT_THROW(wide.validate("t.yaml"), m2as::Error);
  auto orphan = t;
  orphan.material_spread["velvet"] = 0.1;
  EXPECT_THROW(orphan.validate("t.yaml"), m2as::Error);
}
