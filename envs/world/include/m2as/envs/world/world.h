// The world of docs/design.md#world: a map, objects of configurable classes, K robots each with one
// modality, the sensor models, and the navigation (per-object distance fields) that gives path
// distances and observation poses. Built by make_world(options, seed): the same seed gives the
// same world.
//
// Distance to an object (the D of docs/design.md#perceived-environment): the shortest 8-connected path length, in
// metres, from the robot's cell to the nearest *viewpoint* of the object: a traversable cell on its standoff ring
// (cells whose centre is within half a cell diagonal of the circle of radius `observation.standoff` around the object's
// centre) from which the object is in sight (no wall or other object on the line to its centre), in the main component.
// Every object, the target included, is an obstacle for driving; the robot stops on the ring, `standoff` metres from
// the centre, facing the object. One Dijkstra sweep per object (from all its viewpoints) gives its distance from every
// cell, so all robot–object distances of an episode are lookups. Unreachable pairs are reported (std::nullopt, or +inf
// in the matrix), never 0. Robots are not obstacles to each other (they teleport along their paths,
// docs/design.md#motion).
#pragma once

#include <Eigen/Core>

#include <optional>
#include <string>
#include <vector>

#include <torch/arg.h>
#include "m2as/envs/world/distance_field.h"
#include "m2as/envs/world/grid_map.h"
#include "m2as/envs/world/map_generator.h"
#include "m2as/envs/world/nav_grid.h"
#include "m2as/envs/world/object_classes.h"
#include "m2as/envs/world/objects.h"
#include "m2as/envs/world/placement.h"
#include "m2as/envs/world/ray_cast.h"
#include "m2as/envs/world/rng.h"
#include "m2as/envs/world/sensors.h"

namespace m2as::envs {

/// Where a robot observes from and how noisy its pose is.
struct ObservationOptions {
  /// Distance from the object's centre to the observation pose, metres. Must exceed the
  /// largest object's bounding radius plus the robot radius.
  TORCH_ARG(double, standoff) = 0.6;
  /// Standard deviation of the position noise of an observation pose (each axis), metres.
  TORCH_ARG(double, position_noise) = 0.01;
  /// Standard deviation of the heading noise of an observation pose, radians. Keep pose noise
  /// small: 0.03 rad shifts the lidar's profile by 4 beams; with 0.02 m / 0.03 rad an MLP probe
  /// recognises the cube from the lidar 74 % of the time instead of 92 %.
  TORCH_ARG(double, heading_noise) = 0.01;
};

/// Example: `WorldOptions().objects(ObjectOptions().count(4)).distance_scale(10.0)`.
struct WorldOptions {
  /// A ROS map_server YAML to load; empty: a procedural map from `generator` and the seed.
  TORCH_ARG(std::string, map_yaml) = "";
  TORCH_ARG(MapGeneratorOptions, generator);
  TORCH_ARG(ClassTable, classes) = default_class_table();
  TORCH_ARG(ObjectOptions, objects);
  TORCH_ARG(RobotOptions, robots);
  TORCH_ARG(SensorOptions, sensors);
  TORCH_ARG(ObservationOptions, observation);
  /// Path distances are divided by this (metres) when normalised; 0: the map's diagonal.
  TORCH_ARG(double, distance_scale) = 0.0;

 public:
  /// Throws m2as::Error naming `where` and the key for any bad value (class table, sensors,
  /// zero objects or robots, sizes, clearances, a standoff too small for the objects, negative
  /// noise or scale).
  void validate(const std::string& where = "world options") const;
};

struct World {
  GridMap map;
  ClassTable classes;
  std::vector<Object> objects;
  std::vector<Robot> robots;
  SensorOptions sensors;
  ObservationOptions observation;
  double robot_radius = 0.1;
  /// Metres; normalised distance = metres / distance_scale.
  double distance_scale = 1.0;

  // Navigation, derived from map, objects and robot_radius by update_navigation().
  /// Traversable cells with every object blocked.
  NavGrid nav;
  /// Components of nav.traversable and the one all objects are reachable in.
  Components components;
  int main_component = 0;
  /// Per object: its viewpoints, the standoff-ring cells (indices) in sight of the object and in
  /// the main component.
  std::vector<std::vector<int>> viewpoints;
  /// Per object: path length in cells from every cell to the object's nearest viewpoint.
  std::vector<DistanceField> fields;

  Scene scene() const { return Scene{map, objects, classes}; }
  int num_objects() const { return static_cast<int>(objects.size()); }
  int num_robots() const { return static_cast<int>(robots.size()); }
};

/// A world on a procedural map (options.map_yaml empty) or the loaded map_server map, with
/// objects and robots placed from the seed (independent streams: the map from stream 0,
/// objects 1, robots 2 of the seed). Throws m2as::Error for bad options or no room.
World make_world(const WorldOptions& options, uint64_t seed);
/// The same on a given map (to reuse a loaded map for many episodes; options.map_yaml and
/// options.generator are ignored).
World make_world(const GridMap& map, const WorldOptions& options, uint64_t seed);

/// Recomputes nav, components, viewpoints and fields from map, objects and robot_radius (after
/// editing objects by hand). The main component is the largest one holding a viewpoint of
/// every object (of the most objects, when none holds all).
void update_navigation(World& world);

/// Shortest path length in metres from the cell containing `from` to object `object`'s nearest
/// viewpoint; std::nullopt when that cell is not traversable or not connected to the object.
std::optional<double> path_distance(const World& world, const Eigen::Vector2d& from, int object);
/// path_distance / world.distance_scale.
std::optional<double> normalised_path_distance(const World& world, const Eigen::Vector2d& from, int object);
/// K × N matrix of robot–object path distances (metres, or normalised), +inf when unreachable.
Eigen::MatrixXd robot_object_distances(const World& world, bool normalised = true);
/// The cell centres of a shortest path from the cell containing `from` to the object's nearest
/// viewpoint (first the start cell, last the viewpoint); empty when unreachable.
std::vector<Eigen::Vector2d> path_to_object(const World& world, const Eigen::Vector2d& from, int object);
/// Where a robot at `from` stops to observe the object: the centre of the viewpoint cell its
/// shortest path ends in, heading towards the object's centre; std::nullopt if unreachable.
/// This is the robot's new pose after the move (a traversable cell, so distances from it are
/// defined); it senses from observation_pose(world, object, stop.position).
std::optional<Pose2> approach_pose(const World& world, const Eigen::Vector2d& from, int object);

/// The noise-free sensing pose for a robot stopped at `stop`: `stop` moved radially onto the
/// standoff circle (at most half a cell diagonal away), exactly `standoff` metres from the
/// object's centre, facing it. Removes the grid's jitter of the viewing distance.
Pose2 observation_pose(const World& world, int object, const Eigen::Vector2d& stop);

/// A pose with Gaussian noise of `options` on position and heading.
Pose2 perturb_pose(const Pose2& pose, const ObservationOptions& options, Rng& rng);

struct Observation {
  /// The flattened reading (size world.sensors.dim(modality)), values in [0, 1].
  std::vector<float> reading;
  /// The pose the reading was taken from (with its noise).
  Pose2 pose;
};

/// The reading of `modality` from `pose` exactly (no pose noise; sensor noise from rng).
Observation observe_from(const World& world, Modality modality, const Pose2& pose, Rng& rng);
/// A reading of object `object` by `modality` from a random viewpoint (uniform over the
/// object's viewpoints, at observation_pose, with pose noise): what the `env` data set is made
/// of.
Observation observe(const World& world, Modality modality, int object, Rng& rng);
/// Robot `robot` observes object `object` with its modality from the observation_pose of its
/// approach pose (with pose noise). Throws m2as::Error when the object is unreachable from the robot.
Observation observe_by_robot(const World& world, int robot, int object, Rng& rng);

}  // namespace m2as::envs
