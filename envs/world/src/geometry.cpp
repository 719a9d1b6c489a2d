// Analytic ray intersections of docs/design.md#world's object shapes.
#include "m2as/envs/world/geometry.h"

#include <cmath>
#include <limits>

namespace m2as::envs {

double wrap_angle(double angle) {
  angle = std::fmod(angle + kPi, 2.0 * kPi);
  if (angle <= 0.0) angle += 2.0 * kPi;
  return angle - kPi;
}

std::optional<SurfaceHit> intersect_circle(const Eigen::Vector2d& origin, const Eigen::Vector2d& dir,
                                           const Eigen::Vector2d& centre, double radius) {
  const Eigen::Vector2d oc = origin - centre;
  const double c = oc.squaredNorm() - radius * radius;
  if (c <= 0.0) return SurfaceHit{0.0, -dir};
  const double b = oc.dot(dir);       // |dir| = 1
  if (b >= 0.0) return std::nullopt;  // outside and moving away
  const double disc = b * b - c;
  if (disc < 0.0) return std::nullopt;
  // Numerically stable smaller root: t = c / (-b + sqrt(disc)).
  const double t = c / (-b + std::sqrt(disc));
  const Eigen::Vector2d hit = origin + t * dir;
  return SurfaceHit{t, (hit - centre) / radius};
}

std::optional<SurfaceHit> intersect_square(const Eigen::Vector2d& origin, const Eigen::Vector2d& dir,
                                           const Eigen::Vector2d& centre, double half_size, double orientation) {
  const double cs = std::cos(orientation), sn = std::sin(orientation);
  // Into the square's frame: rotate by -orientation.
  const Eigen::Vector2d rel = origin - centre;
  const Eigen::Vector2d o(cs * rel.x() + sn * rel.y(), -sn * rel.x() + cs * rel.y());
  const Eigen::Vector2d d(cs * dir.x() + sn * dir.y(), -sn * dir.x() + cs * dir.y());
  if (std::abs(o.x()) <= half_size && std::abs(o.y()) <= half_size) return SurfaceHit{0.0, -dir};
  const double inf = std::numeric_limits<double>::infinity();
  double t_enter = -inf, t_exit = inf;
  int axis = -1;
  for (int a = 0; a < 2; ++a) {
    if (d[a] == 0.0) {
      if (std::abs(o[a]) > half_size) return std::nullopt;
      continue;
    }
    double t0 = (-half_size - o[a]) / d[a];
    double t1 = (half_size - o[a]) / d[a];
    if (t0 > t1) std::swap(t0, t1);
    if (t0 > t_enter) {
      t_enter = t0;
      axis = a;
    }
    t_exit = std::min(t_exit, t1);
  }
  if (axis < 0 || t_enter > t_exit || t_enter < 0.0) return std::nullopt;
  Eigen::Vector2d n_local = Eigen::Vector2d::Zero();
  n_local[axis] = d[axis] > 0.0 ? -1.0 : 1.0;
  const Eigen::Vector2d normal(cs * n_local.x() - sn * n_local.y(), sn * n_local.x() + cs * n_local.y());
  return SurfaceHit{t_enter, normal};
}

double square_signed_distance(const Eigen::Vector2d& p, const Eigen::Vector2d& centre, double half_size,
                              double orientation) {
  const double cs = std::cos(orientation), sn = std::sin(orientation);
  const Eigen::Vector2d rel = p - centre;
  const Eigen::Vector2d q(std::abs(cs * rel.x() + sn * rel.y()) - half_size,
                          std::abs(-sn * rel.x() + cs * rel.y()) - half_size);
  const Eigen::Vector2d outside = q.cwiseMax(0.0);
  return outside.norm() + std::min(std::max(q.x(), q.y()), 0.0);
}

}  // namespace m2as::envs
