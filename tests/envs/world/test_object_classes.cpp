// Tests of envs/world/src/object_classes.cpp: the identifying modalities of the class table of
// docs/design.md#world and of tables with a twin.
#include <gtest/gtest.h>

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
