// Tests of envs/perceived/src/world_cache.cpp, the perceived environment's world cache
// (docs/design.md#perceived-environment): a kept world is the world its seed builds, the cache keeps no more than its
// capacity, and 0 forgets.
#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "m2as/envs/perceived/world_cache.h"
#include "m2as/envs/world/world.h"

using namespace m2as::envs;

namespace {

WorldOptions small_world() {
  return WorldOptions().objects(ObjectOptions().count(4)).generator(MapGeneratorOptions().width(5).height(5));
}

// Every part of two worlds, bit for bit.
void expect_same_world(const World& a, const World& b) {
  EXPECT_EQ(a.map.width(), b.map.width());
  EXPECT_EQ(a.map.height(), b.map.height());
  EXPECT_EQ(a.map.origin(), b.map.origin());
  EXPECT_EQ(a.map.cells(), b.map.cells());
  ASSERT_EQ(a.num_objects(), b.num_objects());
  for (int n = 0; n < a.num_objects(); ++n) {
    EXPECT_EQ(a.objects[n].position, b.objects[n].position) << "object " << n;
    EXPECT_EQ(a.objects[n].size, b.objects[n].size) << "object " << n;
    EXPECT_EQ(a.objects[n].orientation, b.objects[n].orientation) << "object " << n;
    EXPECT_EQ(a.objects[n].class_id, b.objects[n].class_id) << "object " << n;
    EXPECT_EQ(a.fields[n].values(), b.fields[n].values()) << "object " << n;
  }
  ASSERT_EQ(a.num_robots(), b.num_robots());
  for (int k = 0; k < a.num_robots(); ++k) {
    EXPECT_EQ(a.robots[k].pose.position, b.robots[k].pose.position) << "robot " << k;
    EXPECT_EQ(a.robots[k].pose.heading, b.robots[k].pose.heading) << "robot " << k;
    EXPECT_EQ(a.robots[k].modality, b.robots[k].modality) << "robot " << k;
  }
  EXPECT_EQ(a.viewpoints, b.viewpoints);
  EXPECT_EQ(a.main_component, b.main_component);
  EXPECT_EQ(a.distance_scale, b.distance_scale);
}

}  // namespace

TEST(WorldCache, AKeptWorldEqualsAFreshlyBuiltOne) {
  WorldCache cache(small_world());
  cache.keep(4);
  const auto built = cache.worlds_for({7, 8});  // built, then kept
  ASSERT_TRUE(cache.contains(7) && cache.contains(8));
  const auto copied = cache.worlds_for({8, 7, 7});  // copies of the kept ones
  expect_same_world(copied[0], make_world(small_world(), 8));
  expect_same_world(copied[1], make_world(small_world(), 7));
  expect_same_world(copied[2], make_world(small_world(), 7));
  expect_same_world(built[0], make_world(small_world(), 7));
  // On a given map: the worlds of make_world(map, options, seed).
  const GridMap map = make_world(small_world(), 1).map;
  WorldCache on_map(small_world(), map);
  on_map.keep(1);
  on_map.worlds_for({9});
  expect_same_world(on_map.worlds_for({9})[0], make_world(map, small_world(), 9));
}

TEST(WorldCache, KeepsNoMoreWorldsThanItsCapacity) {
  WorldCache cache(small_world());
  EXPECT_EQ(cache.capacity(), 0u);
  cache.worlds_for({1});
  EXPECT_EQ(cache.size(), 0u);  // keeps none by default
  cache.keep(2);
  const auto worlds = cache.worlds_for({1, 2, 2, 3});  // a seed twice in one call is one world
  EXPECT_EQ(worlds.size(), 4u);
  EXPECT_EQ(cache.size(), 2u);
  EXPECT_TRUE(cache.contains(1) && cache.contains(2));
  EXPECT_FALSE(cache.contains(3));  // no room left when it came
  cache.worlds_for({4, 5});
  EXPECT_EQ(cache.size(), 2u);
  EXPECT_FALSE(cache.contains(4) || cache.contains(5));
}

TEST(WorldCache, ZeroForgetsTheKeptWorlds) {
  WorldCache cache(small_world());
  cache.keep(3);
  cache.worlds_for({1, 2});
  ASSERT_EQ(cache.size(), 2u);
  cache.keep(0);
  EXPECT_EQ(cache.size(), 0u);
  EXPECT_FALSE(cache.contains(1));
  cache.worlds_for({1, 3});
  EXPECT_EQ(cache.size(), 0u);
}
