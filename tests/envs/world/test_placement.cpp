// Tests of envs/world/src/placement.cpp, the seeded placement of objects and robots of docs/design.md#world:
// clearances, determinism, fixed class ids, and the errors when there is no room.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "m2as/envs/world/world.h"
#include "test_util.h"

using namespace m2as::envs;
using m2as::testing::error_of;

namespace {

double bound(const World& w, int n) { return bounding_radius(w.objects[n], w.classes.shape(w.objects[n].class_id)); }

}  // namespace

TEST(Placement, ObjectsKeepTheirClearances) {
  const WorldOptions o;
  for (uint64_t seed : {1, 2, 3}) {
    const World w = make_world(o, seed);
    const double res = w.map.resolution();
    for (int a = 0; a < w.num_objects(); ++a) {
      for (int b = a + 1; b < w.num_objects(); ++b)
        EXPECT_GE((w.objects[a].position - w.objects[b].position).norm(),
                  bound(w, a) + bound(w, b) + o.objects().object_clearance() - 1e-9);
      // No non-free cell centre within bound + wall clearance (less the half-cell convention).
      const double need = bound(w, a) + o.objects().wall_clearance();
      for (int i = 0; i < w.map.width() * w.map.height(); ++i) {
        if (w.map.cells()[i] == static_cast<uint8_t>(CellState::kFree)) continue;
        const Eigen::Vector2d c = w.map.cell_to_world(w.map.cell_of_index(i));
        ASSERT_GE((c - w.objects[a].position).norm(), need + 0.5 * res - 1e-9) << "seed " << seed << " object " << a;
      }
      EXPECT_FALSE(w.viewpoints[a].empty());
    }
    for (int k = 0; k < w.num_robots(); ++k) {
      const Eigen::Vector2d p = w.robots[k].pose.position;
      EXPECT_TRUE(w.nav.is_traversable(w.nav.world_to_cell(p)));
      for (int n = 0; n < w.num_objects(); ++n)
        EXPECT_GE((p - w.objects[n].position).norm() - bound(w, n),
                  o.robots().radius() + o.robots().object_clearance() - 1e-9);
      for (int j = k + 1; j < w.num_robots(); ++j)
        EXPECT_GE((p - w.robots[j].pose.position).norm(),
                  2 * o.robots().radius() + o.robots().robot_clearance() - 1e-9);
    }
  }
}

TEST(Placement, TheViewpointsKeptWhilePlacingAreThoseOfTheFinalGridAndScene) {
  // place_objects filters the earlier objects' viewpoint lists as each object is added instead of
  // computing them again; the lists must equal viewpoints_of on the final grid and scene.
  const WorldOptions o;
  const ClassTable classes = default_class_table();
  for (uint64_t seed : {1, 2, 3, 4, 5, 6}) {
    const GridMap map = generate_map(o.generator(), seed);
    Rng rng(seed);
    const PlacedObjects placed =
        place_objects(map, o.robots().radius(), classes, o.objects(), o.observation().standoff(), rng);
    const Scene scene{map, placed.objects, classes};
    ASSERT_EQ(placed.viewpoints.size(), placed.objects.size());
    size_t total = 0;
    for (int n = 0; n < static_cast<int>(placed.objects.size()); ++n) {
      EXPECT_EQ(placed.viewpoints[n], viewpoints_of(placed.nav, scene, n, o.observation().standoff()))
          << "seed " << seed << " object " << n;
      total += placed.viewpoints[n].size();
    }
    EXPECT_GT(total, placed.objects.size());
  }
}

TEST(Placement, SameSeedSameWorldOtherSeedOtherWorld) {
  const World a = make_world(WorldOptions(), 11), b = make_world(WorldOptions(), 11),
              c = make_world(WorldOptions(), 12);
  EXPECT_EQ(a.map.cells(), b.map.cells());
  ASSERT_EQ(a.num_objects(), b.num_objects());
  for (int n = 0; n < a.num_objects(); ++n) {
    EXPECT_EQ(a.objects[n].position, b.objects[n].position);
    EXPECT_EQ(a.objects[n].class_id, b.objects[n].class_id);
    EXPECT_EQ(a.objects[n].size, b.objects[n].size);
  }
  for (int k = 0; k < a.num_robots(); ++k) EXPECT_EQ(a.robots[k].pose.position, b.robots[k].pose.position);
  EXPECT_NE(a.map.cells(), c.map.cells());
  EXPECT_NE(a.objects[0].position, c.objects[0].position);
}

TEST(Placement, ObjectsOnAGivenMapDoNotDependOnTheMapStream) {
  const GridMap map = generate_map(MapGeneratorOptions(), 99);
  const World a = make_world(map, WorldOptions(), 5), b = make_world(map, WorldOptions(), 5);
  EXPECT_EQ(a.objects[3].position, b.objects[3].position);
}

TEST(Placement, FixedClassIdsAreUsed) {
  const World w = make_world(WorldOptions().objects(ObjectOptions().count(4).class_ids({3, 2, 1, 0})), 1);
  for (int n = 0; n < 4; ++n) EXPECT_EQ(w.objects[n].class_id, 3 - n);
  // Edgy objects are scaled by π/4.
  EXPECT_LE(w.objects[2].size, 0.16 * kPi / 4.0 + 1e-12);
}

TEST(Placement, TooManyObjectsIsAnErrorNamingTheKey) {
  const WorldOptions o = WorldOptions()
                             .generator(MapGeneratorOptions().width(3).height(3).obstacles(0).min_room_size(0))
                             .objects(ObjectOptions().count(40).max_attempts(200));
  const std::string e = error_of([&] { make_world(o, 1); });
  EXPECT_NE(e.find("key 'objects.count'"), std::string::npos) << e;
  EXPECT_NE(e.find("no room for 40 objects"), std::string::npos) << e;
  EXPECT_NE(e.find("procedural map"), std::string::npos) << e;
}

TEST(Placement, TooManyRobotsIsAnErrorNamingTheKey) {
  std::vector<Modality> many(60, Modality::kLidar);
  const WorldOptions o = WorldOptions()
                             .generator(MapGeneratorOptions().width(3).height(3).obstacles(0).min_room_size(0))
                             .objects(ObjectOptions().count(1))
                             .robots(RobotOptions().modalities(many).max_attempts(200));
  const std::string e = error_of([&] { make_world(o, 1); });
  EXPECT_NE(e.find("key 'robots.modalities'"), std::string::npos) << e;
}
