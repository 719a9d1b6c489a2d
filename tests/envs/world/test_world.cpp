// Tests of envs/world/src/world.cpp, the world of docs/design.md#world: sizes, bad options, path distances to
// objects, viewpoints, observations, and a world on a real map.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "m2as/core/error.h"
#include "m2as/envs/world/world.h"
#include "test_util.h"

using namespace m2as::envs;
using m2as::testing::error_of;

TEST(World, DefaultWorldHasSpecSizes) {
  const World w = make_world(WorldOptions(), 1);
  EXPECT_EQ(w.num_objects(), 8);
  ASSERT_EQ(w.num_robots(), 3);
  EXPECT_EQ(w.robots[0].modality, Modality::kCamera);
  EXPECT_EQ(w.robots[1].modality, Modality::kLidar);
  EXPECT_EQ(w.robots[2].modality, Modality::kProximity);
  EXPECT_EQ(w.fields.size(), 8u);
  EXPECT_NEAR(w.distance_scale, w.map.diagonal(), 1e-12);
}

TEST(WorldOptions, BadValuesNameTheKey) {
  EXPECT_NE(error_of([] {
              WorldOptions().objects(ObjectOptions().count(0)).validate("env.yaml");
            }).find("env.yaml: key 'objects.count'"),
            std::string::npos);
  EXPECT_NE(error_of([] {
              WorldOptions().observation(ObservationOptions().standoff(0.2)).validate();
            }).find("key 'observation.standoff'"),
            std::string::npos);
  ClassTable t = default_class_table();
  t.classes[2].colour = "purple";
  const std::string e = error_of([&] { WorldOptions().classes(t).validate("env.yaml"); });
  EXPECT_NE(e.find("key 'classes[2].colour': unknown colour 'purple'"), std::string::npos) << e;
  t = default_class_table();
  t.classes[0].material = "velvet";
  EXPECT_NE(error_of([&] { WorldOptions().classes(t).validate(); }).find("classes[0].material"), std::string::npos);
  EXPECT_NE(error_of([] { WorldOptions().robots(RobotOptions().modalities({})).validate(); }).find("robots.modalities"),
            std::string::npos);
  EXPECT_NE(error_of([] { parse_modality("sonar", "env.yaml: key 'robots.modalities[0]'"); }).find("'sonar'"),
            std::string::npos);
  EXPECT_NE(error_of([] { parse_shape("blob", "k"); }).find("'blob'"), std::string::npos);
}

TEST(WorldPaths, EveryRobotReachesEveryObject) {
  const World w = make_world(WorldOptions(), 3);
  const Eigen::MatrixXd d = robot_object_distances(w, /*normalised=*/false);
  const Eigen::MatrixXd dn = robot_object_distances(w);
  for (int k = 0; k < w.num_robots(); ++k)
    for (int n = 0; n < w.num_objects(); ++n) {
      ASSERT_TRUE(std::isfinite(d(k, n)));
      EXPECT_GT(d(k, n), 0.0);
      // At least the straight-line distance to the standoff ring (less a cell's tolerance).
      const double straight = (w.robots[k].pose.position - w.objects[n].position).norm() - w.observation.standoff();
      EXPECT_GE(d(k, n), straight - w.map.resolution());
      EXPECT_NEAR(dn(k, n), d(k, n) / w.map.diagonal(), 1e-12);
    }
}

TEST(WorldPaths, PathEndsAtAViewpointAndHasThePathLength) {
  const World w = make_world(WorldOptions(), 4);
  const Eigen::Vector2d from = w.robots[0].pose.position;
  for (int n = 0; n < w.num_objects(); ++n) {
    const auto path = path_to_object(w, from, n);
    ASSERT_GE(path.size(), 1u);
    double length = 0.0;
    for (size_t i = 1; i < path.size(); ++i) length += (path[i] - path[i - 1]).norm();
    EXPECT_NEAR(length, *path_distance(w, from, n), 1e-4);
    EXPECT_NEAR((path.back() - w.objects[n].position).norm(), w.observation.standoff(),
                w.map.resolution() * std::sqrt(0.5) + 1e-9);
    const auto pose = approach_pose(w, from, n);
    ASSERT_TRUE(pose.has_value());
    EXPECT_EQ(pose->position, path.back());
    const Eigen::Vector2d to = w.objects[n].position - pose->position;
    EXPECT_NEAR(pose->heading, std::atan2(to.y(), to.x()), 1e-12);
    // From the viewpoint itself the distance is 0.
    EXPECT_EQ(*path_distance(w, pose->position, n), 0.0);
  }
}

TEST(WorldPaths, UnreachableIsReportedNotZero) {
  World w = make_world(WorldOptions(), 4);
  // A point inside a wall / outside the map is not traversable.
  EXPECT_FALSE(path_distance(w, w.map.origin() - Eigen::Vector2d(1.0, 1.0), 0).has_value());
  EXPECT_TRUE(path_to_object(w, w.map.origin() - Eigen::Vector2d(1.0, 1.0), 0).empty());
  EXPECT_FALSE(approach_pose(w, w.map.origin() - Eigen::Vector2d(1.0, 1.0), 0).has_value());
  // Wall off object 0 entirely: its field becomes unreachable from every robot.
  const Object& o = w.objects[0];
  for (int y = 0; y < w.map.height(); ++y)
    for (int x = 0; x < w.map.width(); ++x) {
      const double r = (w.map.cell_to_world({x, y}) - o.position).norm();
      if (r > w.observation.standoff() + 0.15 && r < w.observation.standoff() + 0.3)
        w.map.set(x, y, CellState::kOccupied);
    }
  update_navigation(w);
  const Eigen::MatrixXd d = robot_object_distances(w);
  for (int k = 0; k < w.num_robots(); ++k) {
    const bool inside = (w.robots[k].pose.position - o.position).norm() < w.observation.standoff() + 0.15;
    if (!inside) {
      EXPECT_TRUE(std::isinf(d(k, 0))) << "robot " << k;
    }
  }
  Rng rng(1);
  const bool robot0_inside = (w.robots[0].pose.position - o.position).norm() < w.observation.standoff() + 0.15;
  if (!robot0_inside) {
    EXPECT_THROW(observe_by_robot(w, 0, 0, rng), m2as::Error);
  }
}

TEST(WorldPaths, EveryViewpointSeesItsObject) {
  const World w = make_world(WorldOptions(), 8);
  for (int n = 0; n < w.num_objects(); ++n) {
    ASSERT_FALSE(w.viewpoints[n].empty());
    for (int i : w.viewpoints[n]) {
      const Eigen::Vector2d p = w.nav.cell_to_world(w.nav.cell_of_index(i));
      const Eigen::Vector2d to = w.objects[n].position - p;
      const RayHit hit = cast_ray(w.scene(), p, to.normalized(), to.norm());
      ASSERT_EQ(hit.object, n);
      EXPECT_EQ(w.components.labels[i], w.main_component);
      EXPECT_EQ(w.fields[n].at(i), 0.0f);
    }
  }
}

TEST(Observe, ObservationPoseIsExactlyAtTheStandoffFacingTheObject) {
  const World w = make_world(WorldOptions(), 8);
  const auto stop = approach_pose(w, w.robots[2].pose.position, 1);
  ASSERT_TRUE(stop.has_value());
  const Pose2 pose = observation_pose(w, 1, stop->position);
  EXPECT_NEAR((pose.position - w.objects[1].position).norm(), w.observation.standoff(), 1e-12);
  EXPECT_LE((pose.position - stop->position).norm(), w.map.resolution() * std::sqrt(0.5) + 1e-12);
  const Eigen::Vector2d to = w.objects[1].position - pose.position;
  EXPECT_NEAR(pose.heading, std::atan2(to.y(), to.x()), 1e-12);
}

TEST(Observe, ReadingSizesAndPosesAtTheStandoff) {
  const World w = make_world(WorldOptions(), 6);
  Rng rng(1);
  for (Modality m : kModalities)
    for (int n = 0; n < w.num_objects(); ++n) {
      const Observation ob = observe(w, m, n, rng);
      ASSERT_EQ(static_cast<int>(ob.reading.size()), w.sensors.dim(m));
      for (float v : ob.reading) ASSERT_TRUE(v >= 0.0f && v <= 1.0f);
      EXPECT_NEAR((ob.pose.position - w.objects[n].position).norm(), w.observation.standoff(), 0.12);
    }
}

TEST(Observe, TheObservedObjectIsInTheMiddleOfTheView) {
  WorldOptions o;
  o.observation().position_noise(0.0).heading_noise(0.0);
  const World w = make_world(o, 6);
  for (int n = 0; n < w.num_objects(); ++n) {
    const auto pose = approach_pose(w, w.robots[1].pose.position, n);
    ASSERT_TRUE(pose.has_value());
    const auto hits = cast_beams(w.sensors, Modality::kLidar, w.scene(), *pose);
    const RayHit& mid = hits[hits.size() / 2];
    // The central beam hits this object unless another one stands in between.
    if (mid.kind == HitKind::kObject && mid.object != n) continue;
    EXPECT_EQ(mid.object, n);
    EXPECT_LT(mid.distance, w.observation.standoff());
  }
}

TEST(Observe, ByRobotUsesItsModalityAndIsDeterministic) {
  const World w = make_world(WorldOptions(), 7);
  Rng a(3), b(3);
  const Observation oa = observe_by_robot(w, 0, 2, a), ob = observe_by_robot(w, 0, 2, b);
  EXPECT_EQ(oa.reading, ob.reading);
  EXPECT_EQ(static_cast<int>(oa.reading.size()), w.sensors.dim(w.robots[0].modality));
  EXPECT_EQ(static_cast<int>(observe_by_robot(w, 1, 2, a).reading.size()), w.sensors.dim(Modality::kLidar));
}

TEST(World, PlacesObjectsOnTheTurtlebot3Map) {
  const auto yaml = m2as::testing::maps_dir() / "turtlebot3_world.yaml";
  if (!std::filesystem::exists(yaml)) GTEST_SKIP() << "no maps at " << yaml;
  WorldOptions o = WorldOptions().map_yaml(yaml.string());
  o.objects().count(4).object_clearance(0.2);
  const World w = make_world(o, 2);
  EXPECT_EQ(w.num_objects(), 4);
  for (int n = 0; n < 4; ++n) {
    EXPECT_TRUE(w.map.is_free(w.map.world_to_cell(w.objects[n].position)));
    for (int k = 0; k < w.num_robots(); ++k) EXPECT_TRUE(path_distance(w, w.robots[k].pose.position, n).has_value());
  }
}
