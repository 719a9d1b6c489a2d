// Objects, robots and modalities of SPEC §1 and §4.
#include "m2as/envs/objects.h"

#include <cmath>

#include "m2as/error.h"

namespace m2as::envs {

std::string modality_name(Modality m) {
  switch (m) {
    case Modality::camera: return "camera";
    case Modality::lidar: return "lidar";
    case Modality::proximity: return "proximity";
  }
  return "?";
}

Modality parse_modality(const std::string& name, const std::string& where) {
  for (Modality m : kModalities)
    if (modality_name(m) == name) return m;
  throw Error("m2as: " + where + ": expected 'camera', 'lidar' or 'proximity', got '" + name + "'");
}

double bounding_radius(const Object& object, Shape shape) {
  return shape == Shape::round ? object.size : object.size * std::sqrt(2.0);
}

double signed_distance(const Object& object, Shape shape, const Eigen::Vector2d& p) {
  if (shape == Shape::round) return (p - object.position).norm() - object.size;
  return square_signed_distance(p, object.position, object.size, object.orientation);
}

}  // namespace m2as::envs
