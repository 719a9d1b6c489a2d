// Ray casting against grid walls (DDA) and objects (analytic), docs/design.md#sensors.
#include "m2as/envs/world/ray_cast.h"

#include <cmath>
#include <limits>

namespace m2as::envs {

std::optional<SurfaceHit> cast_ray_grid(const GridMap& map, const Eigen::Vector2d& origin, const Eigen::Vector2d& dir,
                                        double max_range) {
  const double res = map.resolution();
  // Grid coordinates: one unit per cell.
  const Eigen::Vector2d g = (origin - map.origin()) / res;
  int cx = static_cast<int>(std::floor(g.x()));
  int cy = static_cast<int>(std::floor(g.y()));
  if (!map.contains({cx, cy})) return std::nullopt;
  if (map.at(cx, cy) != CellState::kFree) return SurfaceHit{0.0, -dir};
  const double inf = std::numeric_limits<double>::infinity();
  const int sx = dir.x() > 0.0 ? 1 : (dir.x() < 0.0 ? -1 : 0);
  const int sy = dir.y() > 0.0 ? 1 : (dir.y() < 0.0 ? -1 : 0);
  // t (in cells) to the first vertical / horizontal cell boundary, and between boundaries.
  double t_max_x = sx > 0 ? (cx + 1 - g.x()) / dir.x() : (sx < 0 ? (cx - g.x()) / dir.x() : inf);
  double t_max_y = sy > 0 ? (cy + 1 - g.y()) / dir.y() : (sy < 0 ? (cy - g.y()) / dir.y() : inf);
  const double t_dx = sx != 0 ? 1.0 / std::abs(dir.x()) : inf;
  const double t_dy = sy != 0 ? 1.0 / std::abs(dir.y()) : inf;
  const double t_limit = max_range / res;
  while (true) {
    double t;
    Eigen::Vector2d normal;
    if (t_max_x <= t_max_y) {
      t = t_max_x;
      cx += sx;
      t_max_x += t_dx;
      normal = Eigen::Vector2d(-sx, 0.0);
    } else {
      t = t_max_y;
      cy += sy;
      t_max_y += t_dy;
      normal = Eigen::Vector2d(0.0, -sy);
    }
    if (t > t_limit || !map.contains({cx, cy})) return std::nullopt;
    if (map.at(cx, cy) != CellState::kFree) return SurfaceHit{t * res, normal};
  }
}

RayHit cast_ray(const Scene& scene, const Eigen::Vector2d& origin, const Eigen::Vector2d& dir, double max_range) {
  RayHit best;
  best.distance = max_range;
  for (size_t i = 0; i < scene.objects.size(); ++i) {
    const Object& o = scene.objects[i];
    const Shape shape = scene.classes.shape(o.class_id);
    // Cheap reject by the bounding circle.
    const Eigen::Vector2d oc = o.position - origin;
    const double along = oc.dot(dir);
    const double br = bounding_radius(o, shape);
    if (along + br < 0.0 || along - br > best.distance) continue;
    if (oc.squaredNorm() - along * along > br * br) continue;
    const auto hit = shape == Shape::kRound ? intersect_circle(origin, dir, o.position, o.size)
                                            : intersect_square(origin, dir, o.position, o.size, o.orientation);
    if (hit && hit->distance <= best.distance) {
      best.kind = HitKind::kObject;
      best.distance = hit->distance;
      best.object = static_cast<int>(i);
      best.normal = hit->normal;
    }
  }
  if (const auto wall = cast_ray_grid(scene.map, origin, dir, best.distance)) {
    if (best.kind == HitKind::kNone || wall->distance < best.distance) {
      best.kind = HitKind::kWall;
      best.distance = wall->distance;
      best.object = -1;
      best.normal = wall->normal;
    }
  }
  return best;
}

}  // namespace m2as::envs
