// Objects, robots and modalities of docs/design.md#notation, #world.
#include "m2as/envs/world/objects.h"

#include <cmath>

#include "m2as/core/error.h"

namespace m2as {
template <>
const EnumNames<envs::Modality>& enum_names<envs::Modality>() {
  static const EnumNames<envs::Modality> n{{envs::Modality::kCamera, "camera"},
                                           {envs::Modality::kLidar, "lidar"},
                                           {envs::Modality::kProximity, "proximity"}};
  return n;
}
}  // namespace m2as

namespace m2as::envs {

std::string modality_name(Modality m) { return enum_name(m); }

Modality parse_modality(const std::string& name, const std::string& where) { return parse_enum<Modality>(name, where); }

double bounding_radius(const Object& object, Shape shape) {
  return shape == Shape::kRound ? object.size : object.size * std::sqrt(2.0);
}

double signed_distance(const Object& object, Shape shape, const Eigen::Vector2d& p) {
  if (shape == Shape::kRound) return (p - object.position).norm() - object.size;
  return square_signed_distance(p, object.position, object.size, object.orientation);
}

}  // namespace m2as::envs
