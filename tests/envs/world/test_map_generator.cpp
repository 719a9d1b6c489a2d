// Tests of envs/world/src/map_generator.cpp, the procedural maps of docs/design.md#world: connected free space
// the robot can traverse, inner walls and obstacles, determinism under a seed, bad sizes.
#include <gtest/gtest.h>

#include <cstdint>
#include <string>
#include <vector>

#include "m2as/core/error.h"
#include "m2as/envs/world/map_generator.h"
#include "m2as/envs/world/nav_grid.h"

using namespace m2as::envs;

namespace {

int free_components(const GridMap& map) {
  std::vector<uint8_t> mask(map.cells().size());
  for (size_t i = 0; i < mask.size(); ++i) mask[i] = map.cells()[i] == static_cast<uint8_t>(CellState::kFree);
  return connected_components(mask, map.width(), map.height()).count();
}

}  // namespace

TEST(ProceduralMap, FreeSpaceIsConnectedAndTraversableForTheRobot) {
  const MapGeneratorOptions o;
  for (uint64_t seed : {1, 2, 3, 4, 5}) {
    const GridMap map = generate_map(o, seed);
    EXPECT_EQ(map.width(), 160);
    EXPECT_EQ(map.height(), 160);
    EXPECT_EQ(map.count(CellState::kUnknown), 0);
    EXPECT_GT(map.count(CellState::kFree), 160 * 160 / 2) << "seed " << seed;
    EXPECT_EQ(free_components(map), 1) << "seed " << seed;
    const NavGrid nav = make_nav_grid(map, o.robot_radius());
    EXPECT_EQ(connected_components(nav.traversable, nav.width, nav.height).count(), 1) << "seed " << seed;
  }
}

TEST(ProceduralMap, HasInnerWallsAndObstacles) {
  const GridMap map = generate_map(MapGeneratorOptions(), 1);
  // More occupied cells than the 2-cell border alone (4 · 2 · 160 − 16 = 1264).
  EXPECT_GT(map.count(CellState::kOccupied), 1264 + 300);
  const GridMap empty = generate_map(MapGeneratorOptions().min_room_size(0).obstacles(0), 1);
  EXPECT_EQ(empty.count(CellState::kOccupied), 4 * 2 * 160 - 16);
}

TEST(ProceduralMap, SameSeedSameMapOtherSeedOtherMap) {
  const MapGeneratorOptions o = MapGeneratorOptions().width(6).height(5);
  EXPECT_EQ(generate_map(o, 7).cells(), generate_map(o, 7).cells());
  EXPECT_NE(generate_map(o, 7).cells(), generate_map(o, 8).cells());
  EXPECT_EQ(generate_map(o, 7).width(), 120);
  EXPECT_EQ(generate_map(o, 7).height(), 100);
}

TEST(ProceduralMap, BadSizesNameTheKey) {
  try {
    generate_map(MapGeneratorOptions().width(0), 1);
    FAIL() << "expected an error";
  } catch (const m2as::Error& e) {
    EXPECT_NE(std::string(e.what()).find("key 'map.generator.width'"), std::string::npos) << e.what();
  }
  EXPECT_THROW(generate_map(MapGeneratorOptions().door_width(0.1), 1), m2as::Error);
  EXPECT_THROW(generate_map(MapGeneratorOptions().resolution(-1), 1), m2as::Error);
}
