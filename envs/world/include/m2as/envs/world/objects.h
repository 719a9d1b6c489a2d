// Objects (points of interest) and robots of docs/design.md#world: an object is a circle (round class) or an
// oriented square (edgy class) of a class of the ClassTable; a robot is a disc carrying one
// modality.
#pragma once

#include <Eigen/Core>

#include "m2as/envs/world/geometry.h"
#include "m2as/envs/world/modality.h"
#include "m2as/envs/world/object_classes.h"

namespace m2as::envs {

struct Object {
  /// Centre, world frame, metres.
  Eigen::Vector2d position = Eigen::Vector2d::Zero();
  /// Radius of a round object, half side of an edgy (square) one, metres.
  double size = 0.15;
  /// Rotation of an edgy object in radians (drawn for round objects too, unused by them).
  double orientation = 0.0;
  /// Index into the ClassTable.
  int class_id = 0;
};

/// Radius of the smallest circle around the object's centre that contains it (size for round,
/// size·√2 for edgy).
double bounding_radius(const Object& object, Shape shape);
/// Signed distance from p to the object's boundary (negative inside).
double signed_distance(const Object& object, Shape shape, const Eigen::Vector2d& p);

struct Robot {
  Pose2 pose;
  Modality modality = Modality::kCamera;
};

}  // namespace m2as::envs
