// Tests of envs/world/src/ray_cast.cpp, the ray casting of docs/design.md#world against hand-computed scenes:
// walls (DDA), circles and squares, occlusion.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "m2as/envs/world/ray_cast.h"

using namespace m2as::envs;

namespace {

/// 2 m × 2 m of 5 cm cells, all free, origin (0, 0).
GridMap open_map() { return GridMap(40, 40, 0.05); }

/// open_map with an occupied column at x in [1.5, 1.55) (cell column 30).
GridMap map_with_wall() {
  GridMap map = open_map();
  for (int y = 0; y < map.height(); ++y) map.set(30, y, CellState::kOccupied);
  return map;
}

ClassTable table() { return default_class_table(); }  // 0 round, 1 edgy

Object circle(double x, double y, double r) { return Object{{x, y}, r, 0.0, 0}; }
Object square(double x, double y, double half, double orientation) { return Object{{x, y}, half, orientation, 1}; }

}  // namespace

TEST(RayCastGrid, WallAheadAtKnownDistance) {
  const GridMap map = map_with_wall();
  const auto hit = cast_ray_grid(map, {0.5, 1.0}, {1.0, 0.0}, 5.0);
  ASSERT_TRUE(hit.has_value());
  EXPECT_NEAR(hit->distance, 1.0, 1e-9);
  EXPECT_NEAR(hit->normal.x(), -1.0, 1e-12);
  EXPECT_NEAR(hit->normal.y(), 0.0, 1e-12);
}

TEST(RayCastGrid, OblongRayHitsWallAtCosineDistance) {
  const GridMap map = map_with_wall();
  const double a = 30.0 * kPi / 180.0;
  const auto hit = cast_ray_grid(map, {0.525, 0.525}, direction(a), 5.0);
  ASSERT_TRUE(hit.has_value());
  EXPECT_NEAR(hit->distance, (1.5 - 0.525) / std::cos(a), 1e-9);
}

TEST(RayCastGrid, WallBeyondMaxRangeAndLeavingTheMapHitNothing) {
  const GridMap map = map_with_wall();
  EXPECT_FALSE(cast_ray_grid(map, {0.5, 1.0}, {1.0, 0.0}, 0.99).has_value());
  EXPECT_FALSE(cast_ray_grid(map, {0.5, 1.0}, {-1.0, 0.0}, 5.0).has_value());  // out of the map
}

TEST(RayCastGrid, UnknownCellsAreOpaque) {
  GridMap map = open_map();
  for (int y = 0; y < map.height(); ++y) map.set(10, y, CellState::kUnknown);  // x in [0.5, 0.55)
  const auto hit = cast_ray_grid(map, {1.0, 1.0}, {-1.0, 0.0}, 5.0);
  ASSERT_TRUE(hit.has_value());
  EXPECT_NEAR(hit->distance, 0.45, 1e-9);  // enters through the cell's right face x = 0.55
  EXPECT_NEAR(hit->normal.x(), 1.0, 1e-12);
}

TEST(RayCastObjects, CircleHeadOn) {
  const GridMap map = open_map();
  const std::vector<Object> objects{circle(1.5, 1.0, 0.25)};
  const ClassTable classes = table();
  const Scene scene{map, objects, classes};
  const RayHit hit = cast_ray(scene, {0.5, 1.0}, {1.0, 0.0}, 5.0);
  EXPECT_EQ(hit.kind, HitKind::kObject);
  EXPECT_EQ(hit.object, 0);
  EXPECT_NEAR(hit.distance, 0.75, 1e-12);
  EXPECT_NEAR(hit.normal.x(), -1.0, 1e-12);
}

TEST(RayCastObjects, SquareHeadOnAndRotated) {
  const GridMap map = open_map();
  const ClassTable classes = table();
  {
    const std::vector<Object> objects{square(1.5, 1.0, 0.2, 0.0)};
    const RayHit hit = cast_ray(Scene{map, objects, classes}, {0.5, 1.0}, {1.0, 0.0}, 5.0);
    EXPECT_EQ(hit.kind, HitKind::kObject);
    EXPECT_NEAR(hit.distance, 0.8, 1e-12);
    EXPECT_NEAR(hit.normal.x(), -1.0, 1e-12);
    // Off axis onto the same face: x = 1.3 reached at 0.8 / cos θ.
    const RayHit off = cast_ray(Scene{map, objects, classes}, {0.5, 1.0}, direction(0.2), 5.0);
    EXPECT_NEAR(off.distance, 0.8 / std::cos(0.2), 1e-12);
  }
  {
    // Rotated by 45°: the corner points at the ray, 0.2·√2 before the centre.
    const std::vector<Object> objects{square(1.5, 1.0, 0.2, kPi / 4.0)};
    const RayHit hit = cast_ray(Scene{map, objects, classes}, {0.5, 1.0}, {1.0, 0.0}, 5.0);
    EXPECT_NEAR(hit.distance, 1.0 - 0.2 * std::sqrt(2.0), 1e-9);
  }
}

TEST(Occlusion, NearObjectHidesTheOneBehind) {
  const GridMap map = open_map();
  const ClassTable classes = table();
  const std::vector<Object> objects{circle(1.6, 1.0, 0.2), circle(1.1, 1.0, 0.1)};
  const RayHit hit = cast_ray(Scene{map, objects, classes}, {0.5, 1.0}, {1.0, 0.0}, 5.0);
  EXPECT_EQ(hit.object, 1);
  EXPECT_NEAR(hit.distance, 0.5, 1e-12);
}

TEST(Occlusion, WallHidesAnObjectBehindIt) {
  const GridMap map = map_with_wall();
  const ClassTable classes = table();
  const std::vector<Object> objects{circle(1.8, 1.0, 0.1)};
  const RayHit hit = cast_ray(Scene{map, objects, classes}, {0.5, 1.0}, {1.0, 0.0}, 5.0);
  EXPECT_EQ(hit.kind, HitKind::kWall);
  EXPECT_EQ(hit.object, -1);
  EXPECT_NEAR(hit.distance, 1.0, 1e-9);
}

TEST(Occlusion, ObjectInFrontOfAWallIsSeen) {
  const GridMap map = map_with_wall();
  const ClassTable classes = table();
  const std::vector<Object> objects{circle(1.2, 1.0, 0.1)};
  const RayHit hit = cast_ray(Scene{map, objects, classes}, {0.5, 1.0}, {1.0, 0.0}, 5.0);
  EXPECT_EQ(hit.kind, HitKind::kObject);
  EXPECT_NEAR(hit.distance, 0.6, 1e-12);
  // Max range shorter than the object: nothing.
  EXPECT_EQ(cast_ray(Scene{map, objects, classes}, {0.5, 1.0}, {1.0, 0.0}, 0.5).kind, HitKind::kNone);
}
