// Object classes of docs/design.md#world (configuration, not code).
#include "m2as/envs/world/object_classes.h"

#include <set>
#include <sstream>

#include "m2as/core/error.h"

namespace m2as {
template <>
const EnumNames<envs::Shape>& enum_names<envs::Shape>() {
  static const EnumNames<envs::Shape> n{{envs::Shape::kRound, "round"}, {envs::Shape::kEdgy, "edgy"}};
  return n;
}
}  // namespace m2as

namespace m2as::envs {

std::string shape_name(Shape shape) { return enum_name(shape); }

Shape parse_shape(const std::string& name, const std::string& where) { return parse_enum<Shape>(name, where); }

const ObjectClass& ClassTable::at(int id) const {
  if (id < 0 || id >= size()) {
    std::ostringstream msg;
    msg << "class table: class id " << id << " out of range [0, " << size() << ")";
    throw Error(msg.str());
  }
  return classes[id];
}

Eigen::Vector3d ClassTable::rgb(int id) const {
  const auto& c = at(id);
  const auto it = colours.find(c.colour);
  if (it == colours.end()) throw Error("class table: class '" + c.name + "': unknown colour '" + c.colour + "'");
  return it->second;
}

double ClassTable::reflectivity(int id) const {
  const auto& c = at(id);
  const auto it = materials.find(c.material);
  if (it == materials.end()) throw Error("class table: class '" + c.name + "': unknown material '" + c.material + "'");
  return it->second;
}

double ClassTable::spread(int id) const {
  const auto it = material_spread.find(at(id).material);
  return it == material_spread.end() ? 0.0 : it->second;
}

namespace {
template <class Map>
std::string known(const Map& m) {
  std::string s;
  for (const auto& kv : m) s += (s.empty() ? "" : ", ") + kv.first;
  return s.empty() ? "none" : s;
}
}  // namespace

void ClassTable::validate(const std::string& where) const {
  const std::string pre = where + ": key '";
  for (const auto& [name, rgb] : colours) {
    if (!(rgb.minCoeff() >= 0.0 && rgb.maxCoeff() <= 1.0)) {
      std::ostringstream msg;
      msg << pre << "colours." << name << "': expected RGB values in [0, 1], got [" << rgb.x() << ", " << rgb.y()
          << ", " << rgb.z() << "]";
      throw Error(msg.str());
    }
  }
  for (const auto& [name, r] : materials) {
    if (!(r >= 0.0 && r <= 1.0)) {
      std::ostringstream msg;
      msg << pre << "materials." << name << "': expected a reflectivity in [0, 1], got " << r;
      throw Error(msg.str());
    }
  }
  for (const auto& [name, s] : material_spread) {
    const auto it = materials.find(name);
    if (it == materials.end())
      throw Error(pre + "materials." + name + "': a spread for an unknown material (known: " + known(materials) + ")");
    if (!(s > 0.0 && it->second - s >= 0.0 && it->second + s <= 1.0)) {
      std::ostringstream msg;
      msg << pre << "materials." << name << ".spread': expected a positive half-width with [" << it->second
          << " - spread, " << it->second << " + spread] in [0, 1], got " << s;
      throw Error(msg.str());
    }
  }
  if (classes.empty()) throw Error(pre + "classes': expected at least one class, got none");
  std::set<std::string> names;
  for (size_t i = 0; i < classes.size(); ++i) {
    const auto& c = classes[i];
    const std::string key = "classes[" + std::to_string(i) + "]";
    if (c.name.empty()) throw Error(pre + key + ".name': expected a non-empty class name");
    if (!names.insert(c.name).second) throw Error(pre + key + ".name': duplicate class name '" + c.name + "'");
    if (!colours.count(c.colour))
      throw Error(pre + key + ".colour': unknown colour '" + c.colour + "' (known: " + known(colours) + ")");
    if (!materials.count(c.material))
      throw Error(pre + key + ".material': unknown material '" + c.material + "' (known: " + known(materials) + ")");
  }
}

ClassTable default_class_table() {
  ClassTable t;
  t.colours = {{"red", {0.85, 0.1, 0.1}},
               {"green", {0.1, 0.75, 0.1}},
               {"blue", {0.1, 0.2, 0.85}},
               {"yellow", {0.9, 0.85, 0.1}},
               {"white", {0.95, 0.95, 0.95}}};
  t.materials = {{"matte", 0.2}, {"shiny", 0.9}};
  t.classes = {{"green matte cylinder", "green", Shape::kRound, "matte"},
               {"red matte cube", "red", Shape::kEdgy, "matte"},
               {"red matte cylinder", "red", Shape::kRound, "matte"},
               {"red shiny cylinder", "red", Shape::kRound, "shiny"}};
  return t;
}

unsigned identifying_modalities(const ClassTable& table, int id) {
  const auto& me = table.at(id);
  auto noisy = [&](const std::string& material) { return table.material_spread.count(material) > 0; };
  auto tells_apart = [&](unsigned set) {
    for (int other = 0; other < table.size(); ++other) {
      if (other == id) continue;
      const auto& o = table.classes[other];
      const bool differs = ((set & 1u) && o.colour != me.colour) || ((set & 2u) && o.shape != me.shape) ||
                           ((set & 4u) && o.material != me.material && !noisy(o.material) && !noisy(me.material));
      if (!differs) return false;
    }
    return true;
  };
  unsigned best = 0;
  int best_size = 4;
  for (unsigned set = 1; set < 8; ++set) {
    const int size = __builtin_popcount(set);
    if (size < best_size && tells_apart(set)) best = set, best_size = size;
  }
  return best;
}

}  // namespace m2as::envs
