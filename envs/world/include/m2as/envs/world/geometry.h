// 2D geometry of the world of docs/design.md#world (Eigen): poses, and analytic ray intersections with the
// two object shapes, circles (round) and oriented squares (edgy).
#pragma once

#include <Eigen/Core>

#include <optional>

namespace m2as::envs {

constexpr double kPi = 3.14159265358979323846;

/// A planar pose: position in metres (world frame) and heading in radians (0 = +x, counter-
/// clockwise positive).
struct Pose2 {
  Eigen::Vector2d position = Eigen::Vector2d::Zero();
  double heading = 0.0;
};

/// Unit vector of angle `angle`.
inline Eigen::Vector2d direction(double angle) { return {std::cos(angle), std::sin(angle)}; }

/// Wraps an angle into (-pi, pi].
double wrap_angle(double angle);

/// Where a ray meets a surface: distance along the (unit) ray direction and the outward unit
/// normal of the surface there.
struct SurfaceHit {
  double distance = 0.0;
  Eigen::Vector2d normal = Eigen::Vector2d::Zero();
};

/// First intersection with t >= 0 of the ray origin + t·dir (dir a unit vector) with the circle
/// (centre, radius). A ray starting inside the circle hits at t = 0 with normal -dir.
std::optional<SurfaceHit> intersect_circle(const Eigen::Vector2d& origin, const Eigen::Vector2d& dir,
                                           const Eigen::Vector2d& centre, double radius);

/// First intersection with t >= 0 of the ray with the square of half side `half_size` centred at
/// `centre` and rotated by `orientation` (slab method in the square's frame). A ray starting
/// inside hits at t = 0 with normal -dir.
std::optional<SurfaceHit> intersect_square(const Eigen::Vector2d& origin, const Eigen::Vector2d& dir,
                                           const Eigen::Vector2d& centre, double half_size, double orientation);

/// Signed distance from `p` to the boundary of the oriented square (negative inside).
double square_signed_distance(const Eigen::Vector2d& p, const Eigen::Vector2d& centre, double half_size,
                              double orientation);

}  // namespace m2as::envs
