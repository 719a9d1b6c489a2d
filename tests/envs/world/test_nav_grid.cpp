// Tests of envs/world/src/nav_grid.cpp: objects block the cells within the robot radius, and the standoff ring.
#include <gtest/gtest.h>

#include <cmath>

#include "m2as/envs/world/nav_grid.h"
#include "m2as/envs/world/objects.h"

using namespace m2as::envs;

TEST(NavGrid, ObjectsBlockCellsWithinTheRobotRadius) {
  NavGrid nav = make_nav_grid(GridMap(20, 20, 0.1), 0.1);
  block_object(nav, Object{{1.0, 1.0}, 0.2, 0.0, 0}, Shape::kRound);
  EXPECT_FALSE(nav.is_traversable(nav.world_to_cell({1.0, 1.0})));
  // Cell centre (1.25, 1.05): 0.255 from the centre, 0.055 from the boundary: < 0.1 + 0.05.
  EXPECT_FALSE(nav.is_traversable({12, 10}));
  // Cell centre (1.45, 1.05): 0.253 from the boundary.
  EXPECT_TRUE(nav.is_traversable({14, 10}));
}

TEST(NavGrid, StandoffRingIsTheCellsAtTheStandoffDistance) {
  const NavGrid nav = make_nav_grid(GridMap(40, 40, 0.05), 0.0);
  const Eigen::Vector2d centre(1.0, 1.0);
  const auto ring = standoff_ring(nav, centre, 0.5);
  ASSERT_FALSE(ring.empty());
  for (int i : ring)
    EXPECT_NEAR((nav.cell_to_world(nav.cell_of_index(i)) - centre).norm(), 0.5, 0.05 * std::sqrt(0.5) + 1e-9);
  // About 2π · 10 cells of perimeter, the band ~1.4 cells wide.
  EXPECT_GT(ring.size(), 60u);
  EXPECT_LT(ring.size(), 120u);
}
