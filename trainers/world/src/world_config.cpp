// YAML -> envs::WorldOptions / envs::EnvDataOptions (keys in trainers/world/world_config.h; docs/design.md#world).
#include "m2as/trainers/world/world_config.h"

#include <fmt/format.h>

#include <filesystem>
#include <set>

#include "m2as/core/error.h"

namespace m2as::trainers {
namespace {

using envs::kPi;

/// Typed reads of the keys under one prefix, with the messages of Config.
class Reader {
 public:
  Reader(Config& c, std::string prefix) : c_(c), prefix_(std::move(prefix)) {}

  std::string key(const std::string& k) const { return prefix_.empty() ? k : prefix_ + "." + k; }
  [[noreturn]] void fail(const std::string& k, const std::string& what) const {
    throw Error(fmt::format("{}: key '{}': {}", c_.source(), key(k), what));
  }

  int positive_int(const std::string& k, int64_t fallback) { return small_int(k, c_.get_int(key(k), fallback, 1)); }
  int non_negative_int(const std::string& k, int64_t fallback) { return small_int(k, c_.get_int(key(k), fallback, 0)); }
  int small_int(const std::string& k, int64_t v) const {
    if (v > (1 << 30)) fail(k, fmt::format("expected at most {}, got '{}'", 1 << 30, v));
    return static_cast<int>(v);
  }
  double positive(const std::string& k, double fallback) {
    const double v = c_.get_double(key(k), fallback, 0.0);
    if (!(v > 0.0)) fail(k, fmt::format("expected a positive number, got '{}'", v));
    return v;
  }
  double non_negative(const std::string& k, double fallback) { return c_.get_double(key(k), fallback, 0.0); }
  double unit(const std::string& k, double fallback) { return c_.get_double(key(k), fallback, 0.0, 1.0); }
  /// An angle in (0, max], radians.
  double angle(const std::string& k, double fallback, double max, const std::string& range) {
    const double v = c_.get_double(key(k), fallback);
    if (!(v > 0.0 && v <= max)) fail(k, fmt::format("expected an angle in {} radians, got '{}'", range, v));
    return v;
  }
  std::string choice(const std::string& k, const std::string& fallback, const std::vector<std::string>& choices) {
    return c_.get_choice(key(k), fallback, choices);
  }
  Eigen::Vector3d rgb(const std::string& k, const Eigen::Vector3d& fallback) {
    YAML::Node def(YAML::NodeType::Sequence);
    for (int i = 0; i < 3; ++i) def.push_back(fallback[i]);
    def.SetStyle(YAML::EmitterStyle::Flow);
    return parse_rgb(c_.node(key(k), def), k);
  }
  Eigen::Vector3d parse_rgb(const YAML::Node& n, const std::string& k) const {
    const std::string expected = "expected [r, g, b] with each value in [0, 1]";
    if (!n.IsSequence() || n.size() != 3) fail(k, expected + ", got " + describe(n));
    Eigen::Vector3d v;
    for (int i = 0; i < 3; ++i) v[i] = number(n[i], k, expected);
    if (!(v.minCoeff() >= 0.0 && v.maxCoeff() <= 1.0))
      fail(k, fmt::format("{}, got [{}, {}, {}]", expected, v[0], v[1], v[2]));
    return v;
  }
  double number(const YAML::Node& n, const std::string& k, const std::string& expected) const {
    if (!n.IsScalar()) fail(k, expected + ", got " + describe(n));
    try {
      return n.as<double>();
    } catch (const YAML::Exception&) {
      fail(k, expected + ", got " + describe(n));
    }
  }
  static std::string describe(const YAML::Node& n) { return Config::describe(n); }

  Config& config() { return c_; }

 private:
  Config& c_;
  std::string prefix_;
};

template <class Map>
std::string names(const Map& m) {
  std::string s;
  for (const auto& kv : m) s += (s.empty() ? "" : ", ") + kv.first;
  return s.empty() ? "none" : s;
}

YAML::Node flow(YAML::Node n) {
  n.SetStyle(YAML::EmitterStyle::Flow);
  return n;
}

/// colours / materials / classes of `t` as the YAML the reader accepts (the fallback, so the
/// resolved config shows the table in use).
YAML::Node colours_yaml(const envs::ClassTable& t) {
  YAML::Node n(YAML::NodeType::Map);
  for (const auto& [name, rgb] : t.colours) {
    YAML::Node v(YAML::NodeType::Sequence);
    for (int i = 0; i < 3; ++i) v.push_back(rgb[i]);
    n[name] = flow(v);
  }
  return n;
}
YAML::Node materials_yaml(const envs::ClassTable& t) {
  YAML::Node n(YAML::NodeType::Map);
  for (const auto& [name, r] : t.materials) {
    const auto s = t.material_spread.find(name);
    if (s == t.material_spread.end()) {
      n[name] = r;
      continue;
    }
    YAML::Node e(YAML::NodeType::Map);
    e["reflectivity"] = r;
    e["spread"] = s->second;
    n[name] = flow(e);
  }
  return n;
}
YAML::Node classes_yaml(const envs::ClassTable& t) {
  YAML::Node n(YAML::NodeType::Sequence);
  for (const auto& c : t.classes) {
    YAML::Node e(YAML::NodeType::Map);
    e["name"] = c.name;
    e["colour"] = c.colour;
    e["shape"] = envs::shape_name(c.shape);
    e["material"] = c.material;
    n.push_back(flow(e));
  }
  return n;
}

envs::ClassTable read_class_table(Reader& r) {
  Config& c = r.config();
  const envs::ClassTable def = envs::default_class_table();
  envs::ClassTable t;
  const YAML::Node colours = c.node(r.key("colours"), colours_yaml(def));
  if (!colours.IsMap() || colours.size() == 0)
    r.fail("colours", "expected a map of colour names to [r, g, b], got " + Reader::describe(colours));
  for (const auto& kv : colours) {
    const std::string name = kv.first.as<std::string>();
    t.colours[name] = r.parse_rgb(kv.second, "colours." + name);
  }
  const YAML::Node materials = c.node(r.key("materials"), materials_yaml(def));
  if (!materials.IsMap() || materials.size() == 0)
    r.fail("materials", "expected a map of material names to reflectivities, got " + Reader::describe(materials));
  for (const auto& kv : materials) {
    // A material is a reflectivity, or {reflectivity, spread} for a noisy one (docs/design.md#distractor).
    const std::string name = kv.first.as<std::string>(), key = "materials." + name;
    const YAML::Node entry = kv.second;
    if (entry.IsMap()) {
      for (const auto& f : entry) {
        const std::string field = f.first.as<std::string>();
        if (field != "reflectivity" && field != "spread")
          r.fail(key + "." + field, "unknown key (a noisy material has reflectivity and spread)");
      }
      if (!entry["reflectivity"] || !entry["spread"])
        r.fail(key, "expected {reflectivity, spread} (a noisy material has both), got " + Reader::describe(entry));
      const double s = r.number(entry["spread"], key + ".spread", "expected a positive half-width");
      if (!(s > 0.0)) r.fail(key + ".spread", fmt::format("expected a positive half-width, got '{}'", s));
      t.material_spread[name] = s;
    }
    const YAML::Node value = entry.IsMap() ? entry["reflectivity"] : entry;
    const double v = r.number(value, key, "expected a reflectivity in [0, 1]");
    if (!(v >= 0.0 && v <= 1.0)) r.fail(key, fmt::format("expected a reflectivity in [0, 1], got '{}'", v));
    t.materials[name] = v;
  }
  const YAML::Node classes = c.node(r.key("classes"), classes_yaml(def));
  if (!classes.IsSequence() || classes.size() == 0)
    r.fail("classes", "expected a list of classes {name, colour, shape, material}, got " + Reader::describe(classes));
  std::set<std::string> seen;
  for (size_t i = 0; i < classes.size(); ++i) {
    const YAML::Node e = classes[i];
    const std::string k = fmt::format("classes[{}]", i);
    if (!e.IsMap()) r.fail(k, "expected a map {name, colour, shape, material}, got " + Reader::describe(e));
    for (const auto& kv : e) {
      const std::string f = kv.first.as<std::string>();
      if (f != "name" && f != "colour" && f != "shape" && f != "material")
        r.fail(k + "." + f, "unknown key (a class has name, colour, shape, material)");
    }
    auto text = [&](const char* f) {
      const YAML::Node v = e[f];
      if (!v.IsDefined() || v.IsNull()) r.fail(k + "." + f, "missing (a class has name, colour, shape, material)");
      if (!v.IsScalar()) r.fail(k + "." + f, "expected a name, got " + Reader::describe(v));
      return v.Scalar();
    };
    envs::ObjectClass oc;
    oc.name = text("name");
    if (oc.name.empty()) r.fail(k + ".name", "expected a non-empty class name");
    if (!seen.insert(oc.name).second) r.fail(k + ".name", fmt::format("duplicate class name '{}'", oc.name));
    oc.colour = text("colour");
    if (!t.colours.count(oc.colour))
      r.fail(k + ".colour", fmt::format("unknown colour '{}' (known: {})", oc.colour, names(t.colours)));
    const std::string shape = text("shape");
    if (shape != "round" && shape != "edgy")
      r.fail(k + ".shape", fmt::format("expected round or edgy, got '{}'", shape));
    oc.shape = shape == "round" ? envs::Shape::kRound : envs::Shape::kEdgy;
    oc.material = text("material");
    if (!t.materials.count(oc.material))
      r.fail(k + ".material", fmt::format("unknown material '{}' (known: {})", oc.material, names(t.materials)));
    t.classes.push_back(oc);
  }
  return t;
}

/// WorldOptions::validate names keys relative to the world ("objects.count"); prefix them.
void validate_with_prefix(const envs::WorldOptions& o, const Config& c, const std::string& prefix) {
  try {
    o.validate(c.source());
  } catch (const Error& e) {
    std::string msg = e.what();
    const std::string head = c.source() + ": key '";
    if (!prefix.empty() && msg.rfind(head, 0) == 0) msg.insert(head.size(), prefix + ".");
    throw Error(msg);
  }
}

// world.objects: how many, their sizes, clearances and classes.
void read_objects(Reader& r, Config& c, envs::WorldOptions& o, int C) {
  auto& ob = o.objects();
  ob.count(r.positive_int("objects.count", ob.count()));
  ob.size_min(r.positive("objects.size_min", ob.size_min()));
  ob.size_max(r.positive("objects.size_max", ob.size_max()));
  ob.edgy_size_scale(r.positive("objects.edgy_size_scale", ob.edgy_size_scale()));
  ob.object_clearance(r.non_negative("objects.object_clearance", ob.object_clearance()));
  ob.wall_clearance(r.non_negative("objects.wall_clearance", ob.wall_clearance()));
  std::vector<int> ids;
  for (int64_t id : c.get_int_list(r.key("objects.class_ids"), {}, 0, C - 1)) ids.push_back(static_cast<int>(id));
  ob.class_ids(ids);
  ob.max_attempts(r.positive_int("objects.max_attempts", ob.max_attempts()));
}

// world.robots: one modality per robot, sizes and clearances.
void read_robots(Reader& r, Config& c, envs::WorldOptions& o) {
  auto& rb = o.robots();
  YAML::Node def_mods(YAML::NodeType::Sequence);
  for (auto m : rb.modalities()) def_mods.push_back(envs::modality_name(m));
  const YAML::Node mods = c.node(r.key("robots.modalities"), flow(def_mods));
  if (!mods.IsSequence() || mods.size() == 0)
    r.fail("robots.modalities",
           "expected a list of modalities, one per robot (camera, lidar, proximity), got " + Reader::describe(mods));
  std::vector<envs::Modality> modalities;
  for (size_t k = 0; k < mods.size(); ++k) {
    const std::string name = mods[k].IsScalar() ? mods[k].Scalar() : "";
    if (name != "camera" && name != "lidar" && name != "proximity")
      r.fail(fmt::format("robots.modalities[{}]", k),
             "expected camera, lidar or proximity, got " + Reader::describe(mods[k]));
    modalities.push_back(envs::parse_modality(name, c.source()));
  }
  rb.modalities(modalities);
  rb.radius(r.non_negative("robots.radius", rb.radius()));
  rb.object_clearance(r.non_negative("robots.object_clearance", rb.object_clearance()));
  rb.robot_clearance(r.non_negative("robots.robot_clearance", rb.robot_clearance()));
  rb.max_attempts(r.positive_int("robots.max_attempts", rb.max_attempts()));
}

// world.generator: the procedural map (its robot_radius defaults to robots.radius).
void read_generator(Reader& r, envs::WorldOptions& o) {
  auto& g = o.generator();
  g.width(r.positive("generator.width", g.width()));
  g.height(r.positive("generator.height", g.height()));
  g.resolution(r.positive("generator.resolution", g.resolution()));
  if (g.width() < 10 * g.resolution())
    r.fail("generator.width", fmt::format("expected at least 10 cells (10 x resolution metres), got '{}'", g.width()));
  if (g.height() < 10 * g.resolution())
    r.fail("generator.height",
           fmt::format("expected at least 10 cells (10 x resolution metres), got '{}'", g.height()));
  g.wall_thickness(r.positive("generator.wall_thickness", g.wall_thickness()));
  g.min_room_size(r.non_negative("generator.min_room_size", g.min_room_size()));
  g.robot_radius(r.non_negative("generator.robot_radius", o.robots().radius()));
  g.door_width(r.positive("generator.door_width", g.door_width()));
  if (!(g.door_width() > 2.0 * g.robot_radius() + g.resolution()))
    r.fail("generator.door_width",
           fmt::format("expected a width above 2 x generator.robot_radius + one cell ({} m), got '{}'",
                       2.0 * g.robot_radius() + g.resolution(), g.door_width()));
  g.obstacles(r.non_negative_int("generator.obstacles", g.obstacles()));
  g.obstacle_min_size(r.positive("generator.obstacle_min_size", g.obstacle_min_size()));
  g.obstacle_max_size(r.positive("generator.obstacle_max_size", g.obstacle_max_size()));
  if (g.obstacle_max_size() < g.obstacle_min_size())
    r.fail("generator.obstacle_max_size",
           fmt::format("expected a size >= generator.obstacle_min_size, got '{}'", g.obstacle_max_size()));
  g.round_obstacle_fraction(r.unit("generator.round_obstacle_fraction", g.round_obstacle_fraction()));
}

// world.observation: where a robot stands to observe, and its pose noise.
void read_observation(Reader& r, envs::WorldOptions& o) {
  auto& obs = o.observation();
  obs.standoff(r.positive("observation.standoff", obs.standoff()));
  obs.position_noise(r.non_negative("observation.position_noise", obs.position_noise()));
  obs.heading_noise(r.non_negative("observation.heading_noise", obs.heading_noise()));
}

// world.sensors: camera, lidar and proximity.
void read_sensors(Reader& r, envs::WorldOptions& o) {
  auto& cam = o.sensors().camera();
  cam.width(r.positive_int("sensors.camera.width", cam.width()));
  cam.fov(r.angle("sensors.camera.fov", cam.fov(), kPi - 1e-9, "(0, pi)"));
  cam.max_range(r.positive("sensors.camera.max_range", cam.max_range()));
  const std::string shading = r.choice("sensors.camera.shading",
                                       cam.shading() == envs::CameraShading::kFlat      ? "flat"
                                       : cam.shading() == envs::CameraShading::kLambert ? "lambert"
                                                                                        : "surface_distance",
                                       {"flat", "surface_distance", "lambert"});
  cam.shading(shading == "flat"      ? envs::CameraShading::kFlat
              : shading == "lambert" ? envs::CameraShading::kLambert
                                     : envs::CameraShading::kSurfaceDistance);
  cam.attenuation(r.non_negative("sensors.camera.attenuation", cam.attenuation()));
  cam.ambient(r.unit("sensors.camera.ambient", cam.ambient()));
  cam.wall_colour(r.rgb("sensors.camera.wall_colour", cam.wall_colour()));
  cam.background(r.rgb("sensors.camera.background", cam.background()));
  cam.noise(r.non_negative("sensors.camera.noise", cam.noise()));

  auto& lid = o.sensors().lidar();
  lid.beams(r.positive_int("sensors.lidar.beams", lid.beams()));
  lid.fov(r.angle("sensors.lidar.fov", lid.fov(), 2.0 * kPi, "(0, 2 pi]"));
  lid.max_range(r.positive("sensors.lidar.max_range", lid.max_range()));
  lid.noise(r.non_negative("sensors.lidar.noise", lid.noise()));

  auto& prox = o.sensors().proximity();
  prox.beams(r.positive_int("sensors.proximity.beams", prox.beams()));
  prox.fov(r.angle("sensors.proximity.fov", prox.fov(), 2.0 * kPi, "(0, 2 pi]"));
  prox.max_range(r.positive("sensors.proximity.max_range", prox.max_range()));
  prox.wall_reflectivity(r.unit("sensors.proximity.wall_reflectivity", prox.wall_reflectivity()));
  prox.no_hit(r.unit("sensors.proximity.no_hit", prox.no_hit()));
  prox.noise(r.non_negative("sensors.proximity.noise", prox.noise()));
}

}  // namespace

envs::WorldOptions read_world_options(Config& c, const std::string& prefix) {
  Reader r(c, prefix);
  envs::WorldOptions o;
  o.map_yaml(c.get_string(r.key("map"), o.map_yaml()));
  if (!o.map_yaml().empty() && !std::filesystem::is_regular_file(o.map_yaml()))
    r.fail("map", fmt::format("no map_server YAML file '{}' (a relative path is relative to the working "
                              "directory, {})",
                              o.map_yaml(), std::filesystem::current_path().string()));
  o.classes(read_class_table(r));
  read_objects(r, c, o, o.classes().size());
  read_robots(r, c, o);
  read_generator(r, o);
  read_observation(r, o);
  read_sensors(r, o);
  o.distance_scale(r.non_negative("distance_scale", o.distance_scale()));
  validate_with_prefix(o, c, prefix);
  return o;
}

envs::WorldOptions read_world_section(Config& c) {
  auto o = read_world_options(c, "world");
  c.check_no_unknown_keys({"world"});
  return o;
}

EnvDataConfig read_env_data_config(Config& c) {
  EnvDataConfig out;
  const auto seed = c.get_int("seed", 1, 0);
  c.get_choice("data.dataset", "env", {"env"});
  c.ignore({"data.dir"});
  auto& d = out.data;
  d.samples(c.get_int("data.samples", d.samples(), 2));
  c.check_memory("data.samples", d.samples(), 4 * 256 * 2.0);  // ~224 floats of readings, kept twice
  d.test_fraction(c.get_double("data.test_fraction", d.test_fraction(), 1e-4, 0.5));
  d.seed(static_cast<uint64_t>(c.get_int("data.seed", seed, 0)));
  d.worlds(c.get_int("data.generate.worlds", d.worlds(), 2));
  d.balanced(c.get_bool("data.generate.balanced", d.balanced()));
  d.max_world_failures(
      static_cast<int>(c.get_int("data.generate.max_world_failures", d.max_world_failures(), 1, 1 << 20)));
  out.world = read_world_options(c, "world");
  c.check_no_unknown_keys({"world", "data"});
  out.resolved_yaml = c.resolved_yaml();
  return out;
}

}  // namespace m2as::trainers
