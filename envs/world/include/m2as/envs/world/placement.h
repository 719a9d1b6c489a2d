// Seeded placement of objects (PoIs) and robots in reachable free space with clearance
// (docs/design.md#objects): every object keeps away from walls and other objects, and has at least
// one standoff cell (where a robot stops to observe it) in one common traversable component;
// robots are placed in that component, clear of the objects and of each other.
#pragma once

#include <string>
#include <vector>

#include <torch/arg.h>
#include "m2as/envs/world/geometry.h"
#include "m2as/envs/world/grid_map.h"
#include "m2as/envs/world/nav_grid.h"
#include "m2as/envs/world/object_classes.h"
#include "m2as/envs/world/objects.h"
#include "m2as/envs/world/ray_cast.h"
#include "m2as/envs/world/rng.h"

namespace m2as::envs {

struct ObjectOptions {
  /// Number of objects N (>= 1).
  TORCH_ARG(int, count) = 8;
  /// Size range, metres, drawn uniformly per object: a round object's radius; an edgy object's
  /// half side is that times edgy_size_scale.
  TORCH_ARG(double, size_min) = 0.12;
  TORCH_ARG(double, size_max) = 0.16;
  /// π/4 by default: a square of half side π/4·r has on average (over orientations) the width
  /// of a circle of radius r, so the silhouette width alone does not tell shape.
  TORCH_ARG(double, edgy_size_scale) = kPi / 4.0;
  /// Minimum gap between the bounding circles of two objects, metres.
  TORCH_ARG(double, object_clearance) = 0.3;
  /// Minimum gap between an object's bounding circle and any non-free cell, metres.
  TORCH_ARG(double, wall_clearance) = 0.2;
  /// Fixed class ids, one per object (then its size must equal count); empty: each object's
  /// class drawn uniformly from the table.
  TORCH_ARG(std::vector<int>, class_ids) = {};
  /// Position draws per object before placement gives up with an error.
  TORCH_ARG(int, max_attempts) = 2000;
};

struct RobotOptions {
  /// One entry per robot (K = size): the modality it carries.
  TORCH_ARG(std::vector<Modality>, modalities) = {Modality::kCamera, Modality::kLidar, Modality::kProximity};
  /// Robot disc radius, metres: obstacles are inflated by it for path planning.
  TORCH_ARG(double, radius) = 0.1;
  /// Minimum gap between a robot's disc and an object's bounding circle at placement, metres.
  TORCH_ARG(double, object_clearance) = 0.2;
  /// Minimum gap between two robots' discs at placement, metres.
  TORCH_ARG(double, robot_clearance) = 0.1;
  /// Position draws per robot before placement gives up with an error.
  TORCH_ARG(int, max_attempts) = 2000;
};

/// Objects placed in a map, with the navigation grid they leave.
struct PlacedObjects {
  std::vector<Object> objects;
  /// The map's traversable cells with every object blocked (block_object).
  NavGrid nav;
  /// Components of nav.traversable.
  Components components;
  /// The component that holds a viewpoint of every object (the largest such one).
  int main_component = 0;
  /// viewpoints_of(nav, scene, n, standoff) of every object n, kept up to date while placing
  /// (so that nobody has to compute them again).
  std::vector<std::vector<int>> viewpoints;
};

/// The viewpoints of object `object`: the cells of its standoff ring (standoff_ring) from whose
/// centre the object is in sight, i.e. the ray towards the object's centre meets this object
/// first (no wall and no other object in between). Cell indices in increasing order.
std::vector<int> viewpoints_of(const NavGrid& nav, const Scene& scene, int object, double standoff);

/// Places options.count objects: per object, class (the fixed id or a uniform draw), size,
/// orientation, then positions drawn uniformly from the free cells (with a uniform offset in
/// the cell) until one keeps the clearances and leaves every placed object's standoff ring
/// (radius `standoff` around its centre) reachable in a common component, from viewpoints in
/// sight of the object (viewpoints_of). Throws m2as::Error
/// naming the map and the key 'objects.count' when an object does not fit after max_attempts
/// draws.
PlacedObjects place_objects(const GridMap& map, double robot_radius, const ClassTable& classes,
                            const ObjectOptions& options, double standoff, Rng& rng);

/// Places one robot per options.modalities entry at a cell centre of the main component, clear
/// of the objects and the other robots, with a uniform heading. Throws m2as::Error naming the key
/// 'robots.modalities' when a robot does not fit.
std::vector<Robot> place_robots(const PlacedObjects& placed, const ClassTable& classes, const RobotOptions& options,
                                Rng& rng, const std::string& map_source = "");

}  // namespace m2as::envs
