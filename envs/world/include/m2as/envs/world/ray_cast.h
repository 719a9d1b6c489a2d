// 2D ray casting of docs/design.md#sensors: rays against the grid walls (DDA grid traversal,
// Amanatides & Woo) and analytically against the objects (circles and oriented squares); the
// first surface hit wins, so walls and other objects occlude.
#pragma once

#include <Eigen/Core>

#include <optional>
#include <vector>

#include "m2as/envs/world/geometry.h"
#include "m2as/envs/world/grid_map.h"
#include "m2as/envs/world/object_classes.h"
#include "m2as/envs/world/objects.h"

namespace m2as::envs {

/// What the sensors see: the map, the objects and their classes (a non-owning view).
struct Scene {
  const GridMap& map;
  const std::vector<Object>& objects;
  const ClassTable& classes;
};

enum class HitKind { kNone, kWall, kObject };

struct RayHit {
  HitKind kind = HitKind::kNone;
  /// Distance from the ray origin to the surface, metres (the max range when kind == none).
  double distance = 0.0;
  /// Index into Scene::objects when kind == object, else -1.
  int object = -1;
  /// Outward unit normal of the surface at the hit (zero when kind == none).
  Eigen::Vector2d normal = Eigen::Vector2d::Zero();
};

/// First non-free cell (occupied or unknown: both opaque) met by the ray origin + t·dir (dir a
/// unit vector) within max_range metres, by DDA traversal of the cells; the distance is where
/// the ray enters that cell, the normal the face it enters through. A ray that leaves the map
/// hits nothing. A ray starting in a non-free cell hits at 0.
std::optional<SurfaceHit> cast_ray_grid(const GridMap& map, const Eigen::Vector2d& origin, const Eigen::Vector2d& dir,
                                        double max_range);

/// The first surface (wall or object) the ray meets within max_range.
RayHit cast_ray(const Scene& scene, const Eigen::Vector2d& origin, const Eigen::Vector2d& dir, double max_range);

}  // namespace m2as::envs
