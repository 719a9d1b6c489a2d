// The object (PoI) classes of docs/design.md#world as configuration, not code: each class names a colour
// (seen by the camera), a shape (round / edgy, seen by the lidar) and a material (seen by the
// proximity sensor). Colours and materials are named entries of the table (name -> RGB,
// name -> reflectivity), so a config can add a colour or a material without code.
#pragma once

#include <Eigen/Core>

#include <map>
#include <string>
#include <vector>

#include "m2as/core/enum_names.h"

namespace m2as::envs {
enum class Shape { kRound, kEdgy };
}  // namespace m2as::envs

namespace m2as {
/// round, edgy.
template <>
const EnumNames<envs::Shape>& enum_names<envs::Shape>();
}  // namespace m2as

namespace m2as::envs {

/// "round" / "edgy".
std::string shape_name(Shape shape);
/// Parses "round" / "edgy"; throws m2as::Error naming `where` (e.g. "configs/env.yaml: key
/// 'classes[1].shape'") for anything else.
Shape parse_shape(const std::string& name, const std::string& where);

struct ObjectClass {
  /// Human-readable name, e.g. "green matte cylinder" (unique in a table).
  std::string name;
  /// Key into ClassTable::colours.
  std::string colour;
  Shape shape = Shape::kRound;
  /// Key into ClassTable::materials.
  std::string material;
};

struct ClassTable {
  /// Colour name -> RGB, each channel in [0, 1].
  std::map<std::string, Eigen::Vector3d> colours;
  /// Material name -> reflectivity in [0, 1] (what the proximity sensor reads).
  std::map<std::string, double> materials;
  /// Material name -> half-width s > 0 of a noisy material: each reading draws its reflectivity uniformly from
  /// [r − s, r + s] (docs/design.md#distractor). Materials not named here read r.
  std::map<std::string, double> material_spread;
  /// The classes; a class id is an index into this list.
  std::vector<ObjectClass> classes;

  int size() const { return static_cast<int>(classes.size()); }
  /// The class `id`; throws m2as::Error for an id outside [0, size()).
  const ObjectClass& at(int id) const;
  Eigen::Vector3d rgb(int id) const;
  double reflectivity(int id) const;
  /// The half-width of class `id`'s material (0 unless it is noisy).
  double spread(int id) const;
  Shape shape(int id) const { return at(id).shape; }

  /// Throws m2as::Error naming `where` and the key (e.g. "configs/env.yaml: key
  /// 'classes[2].colour': unknown colour 'blue' (known: green, red)") for an empty table,
  /// an unknown colour or material, an RGB or reflectivity outside [0, 1], a spread that is not positive, names no
  /// material or reaches outside [0, 1], an empty or duplicate class name.
  void validate(const std::string& where) const;
};

/// The smallest set of modalities whose attributes (camera: colour, lidar: shape, proximity:
/// material) tell class `id` apart from every other class of the table, as bits 1 << Modality
/// (the first such set by size, then by bits); 0 when no set does (a twin class). A noisy material (one with a
/// spread) tells no class apart: its readings cover the others'. docs/design.md#world's table gives camera, lidar,
/// all three, proximity.
unsigned identifying_modalities(const ClassTable& table, int id);

/// docs/design.md#world's table: 0 green matte cylinder, 1 red matte cube, 2 red matte cylinder, 3 red shiny
/// cylinder. Colours red (0.85, 0.1, 0.1), green (0.1, 0.75, 0.1) (plus blue, yellow, white for
/// configs to use); materials matte 0.2, shiny 0.9.
ClassTable default_class_table();

}  // namespace m2as::envs
