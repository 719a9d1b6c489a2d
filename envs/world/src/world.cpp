// The world of docs/design.md#world: make_world, navigation queries and observations.
#include "m2as/envs/world/world.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "m2as/core/error.h"
#include "m2as/envs/world/ros_map.h"

namespace m2as::envs {
namespace {

[[noreturn]] void bad(const std::string& where, const std::string& key, const std::string& expected, double got) {
  throw key_error(where, key, expected, got);
}

/// Viewpoints (of `all`, the viewpoints_of every object, those in the main component) and
/// distance fields from nav, components and main_component.
void compute_fields(World& w, const std::vector<std::vector<int>>& all) {
  w.viewpoints.assign(w.objects.size(), {});
  for (size_t n = 0; n < w.objects.size(); ++n)
    for (int i : all[n])
      if (w.main_component > 0 && w.components.labels[i] == w.main_component) w.viewpoints[n].push_back(i);
  w.fields = compute_distance_fields(w.nav, w.viewpoints);
}

const DistanceField& field_of(const World& world, int object) {
  if (object < 0 || object >= world.num_objects()) {
    std::ostringstream msg;
    msg << "world: object index " << object << " out of range [0, " << world.num_objects() << ")";
    throw Error(msg.str());
  }
  return world.fields[object];
}

}  // namespace

void WorldOptions::validate(const std::string& where) const {
  classes().validate(where);
  sensors().validate(where);
  const auto& o = objects();
  if (o.count() < 1) bad(where, "objects.count", "a positive integer", o.count());
  if (!(o.size_min() > 0.0)) bad(where, "objects.size_min", "a positive number", o.size_min());
  if (!(o.size_max() >= o.size_min())) bad(where, "objects.size_max", "a number >= objects.size_min", o.size_max());
  if (!(o.edgy_size_scale() > 0.0)) bad(where, "objects.edgy_size_scale", "a positive number", o.edgy_size_scale());
  if (!(o.object_clearance() >= 0.0)) bad(where, "objects.object_clearance", "a number >= 0", o.object_clearance());
  if (!(o.wall_clearance() >= 0.0)) bad(where, "objects.wall_clearance", "a number >= 0", o.wall_clearance());
  if (o.max_attempts() < 1) bad(where, "objects.max_attempts", "a positive integer", o.max_attempts());
  if (!o.class_ids().empty()) {
    if (static_cast<int>(o.class_ids().size()) != o.count())
      bad(where, "objects.class_ids", "one class id per object (objects.count = " + std::to_string(o.count()) + ")",
          static_cast<double>(o.class_ids().size()));
    for (int id : o.class_ids())
      if (id < 0 || id >= classes().size())
        bad(where, "objects.class_ids", "class ids in [0, " + std::to_string(classes().size()) + ")", id);
  }
  const auto& r = robots();
  if (r.modalities().empty()) bad(where, "robots.modalities", "at least one robot", 0);
  if (!(r.radius() >= 0.0)) bad(where, "robots.radius", "a number >= 0", r.radius());
  if (!(r.object_clearance() >= 0.0)) bad(where, "robots.object_clearance", "a number >= 0", r.object_clearance());
  if (!(r.robot_clearance() >= 0.0)) bad(where, "robots.robot_clearance", "a number >= 0", r.robot_clearance());
  if (r.max_attempts() < 1) bad(where, "robots.max_attempts", "a positive integer", r.max_attempts());
  const auto& obs = observation();
  double largest = 0.0;
  for (const auto& c : classes().classes)
    largest = std::max(largest,
                       c.shape == Shape::kRound ? o.size_max() : o.size_max() * o.edgy_size_scale() * std::sqrt(2.0));
  if (!(obs.standoff() > largest + r.radius())) {
    std::ostringstream e;
    e << "a distance above the largest object's bounding radius plus the robot radius (" << largest + r.radius()
      << " m)";
    bad(where, "observation.standoff", e.str(), obs.standoff());
  }
  if (!(obs.position_noise() >= 0.0)) bad(where, "observation.position_noise", "a number >= 0", obs.position_noise());
  if (!(obs.heading_noise() >= 0.0)) bad(where, "observation.heading_noise", "a number >= 0", obs.heading_noise());
  if (!(distance_scale() >= 0.0)) bad(where, "distance_scale", "a number >= 0 (0: the map diagonal)", distance_scale());
}

World make_world(const WorldOptions& options, uint64_t seed) {
  options.validate();
  if (!options.map_yaml().empty()) return make_world(load_ros_map(options.map_yaml()), options, seed);
  return make_world(generate_map(options.generator(), derive_seed(seed, 0)), options, seed);
}

World make_world(const GridMap& map, const WorldOptions& options, uint64_t seed) {
  options.validate();
  World w;
  w.map = map;
  w.classes = options.classes();
  w.sensors = options.sensors();
  w.observation = options.observation();
  w.robot_radius = options.robots().radius();
  w.distance_scale = options.distance_scale() > 0.0 ? options.distance_scale() : map.diagonal();
  Rng object_rng(derive_seed(seed, 1));
  PlacedObjects placed =
      place_objects(w.map, w.robot_radius, w.classes, options.objects(), w.observation.standoff(), object_rng);
  Rng robot_rng(derive_seed(seed, 2));
  w.robots = place_robots(placed, w.classes, options.robots(), robot_rng, map.source());
  w.objects = std::move(placed.objects);
  w.nav = std::move(placed.nav);
  w.components = std::move(placed.components);
  w.main_component = placed.main_component;
  compute_fields(w, placed.viewpoints);
  return w;
}

void update_navigation(World& w) {
  w.nav = make_nav_grid(w.map, w.robot_radius);
  for (const Object& o : w.objects) block_object(w.nav, o, w.classes.shape(o.class_id));
  w.components = connected_components(w.nav.traversable, w.nav.width, w.nav.height);
  // The component holding viewpoints of the most objects; ties: the larger component.
  std::vector<int> objects_in(w.components.sizes.size(), 0);
  std::vector<std::vector<int>> all(w.objects.size());
  for (int n = 0; n < w.num_objects(); ++n) {
    all[n] = viewpoints_of(w.nav, w.scene(), n, w.observation.standoff());
    std::vector<int> labels;
    for (int i : all[n])
      if (w.components.labels[i] > 0) labels.push_back(w.components.labels[i]);
    std::sort(labels.begin(), labels.end());
    labels.erase(std::unique(labels.begin(), labels.end()), labels.end());
    for (int l : labels) ++objects_in[l];
  }
  int best = w.components.largest();
  for (int l = 1; l < static_cast<int>(objects_in.size()); ++l)
    if (objects_in[l] > objects_in[best] ||
        (objects_in[l] == objects_in[best] && w.components.sizes[l] > w.components.sizes[best]))
      best = l;
  w.main_component = best;
  compute_fields(w, all);
}

std::optional<double> path_distance(const World& world, const Eigen::Vector2d& from, int object) {
  const DistanceField& f = field_of(world, object);
  const float d = f.at(world.nav.world_to_cell(from));
  if (!(d < DistanceField::kUnreachable)) return std::nullopt;
  return static_cast<double>(d) * world.nav.resolution;
}

std::optional<double> normalised_path_distance(const World& world, const Eigen::Vector2d& from, int object) {
  const auto d = path_distance(world, from, object);
  if (!d) return std::nullopt;
  return *d / world.distance_scale;
}

Eigen::MatrixXd robot_object_distances(const World& world, bool normalised) {
  Eigen::MatrixXd out(world.num_robots(), world.num_objects());
  for (int k = 0; k < world.num_robots(); ++k)
    for (int n = 0; n < world.num_objects(); ++n) {
      const auto d = path_distance(world, world.robots[k].pose.position, n);
      out(k, n) = d ? (normalised ? *d / world.distance_scale : *d) : std::numeric_limits<double>::infinity();
    }
  return out;
}

std::vector<Eigen::Vector2d> path_to_object(const World& world, const Eigen::Vector2d& from, int object) {
  std::vector<Eigen::Vector2d> out;
  for (const Cell& c : field_of(world, object).descend(world.nav.world_to_cell(from)))
    out.push_back(world.nav.cell_to_world(c));
  return out;
}

std::optional<Pose2> approach_pose(const World& world, const Eigen::Vector2d& from, int object) {
  const auto cells = field_of(world, object).descend(world.nav.world_to_cell(from));
  if (cells.empty()) return std::nullopt;
  Pose2 pose;
  pose.position = world.nav.cell_to_world(cells.back());
  const Eigen::Vector2d to = world.objects[object].position - pose.position;
  pose.heading = std::atan2(to.y(), to.x());
  return pose;
}

Pose2 observation_pose(const World& world, int object, const Eigen::Vector2d& stop) {
  field_of(world, object);  // range check
  const Eigen::Vector2d centre = world.objects[object].position;
  const Eigen::Vector2d away = stop - centre;
  const double d = away.norm();
  Pose2 pose;
  pose.position = d > 0.0 ? Eigen::Vector2d(centre + world.observation.standoff() / d * away) : stop;
  pose.heading = std::atan2(-away.y(), -away.x());
  return pose;
}

Pose2 perturb_pose(const Pose2& pose, const ObservationOptions& options, Rng& rng) {
  Pose2 out = pose;
  const double nx = rng.normal(), ny = rng.normal(), nh = rng.normal();
  out.position += options.position_noise() * Eigen::Vector2d(nx, ny);
  out.heading = wrap_angle(pose.heading + options.heading_noise() * nh);
  return out;
}

Observation observe_from(const World& world, Modality modality, const Pose2& pose, Rng& rng) {
  return Observation{sense(world.sensors, modality, world.scene(), pose, rng), pose};
}

Observation observe(const World& world, Modality modality, int object, Rng& rng) {
  field_of(world, object);  // range check
  const auto& views = world.viewpoints[object];
  if (views.empty()) {
    std::ostringstream msg;
    msg << world.map.source() << ": object " << object << " has no reachable viewpoint at standoff "
        << world.observation.standoff() << " m";
    throw Error(msg.str());
  }
  const Pose2 pose = observation_pose(
      world, object, world.nav.cell_to_world(world.nav.cell_of_index(views[rng.uniform_int(views.size())])));
  return observe_from(world, modality, perturb_pose(pose, world.observation, rng), rng);
}

Observation observe_by_robot(const World& world, int robot, int object, Rng& rng) {
  if (robot < 0 || robot >= world.num_robots()) {
    std::ostringstream msg;
    msg << "world: robot index " << robot << " out of range [0, " << world.num_robots() << ")";
    throw Error(msg.str());
  }
  const auto pose = approach_pose(world, world.robots[robot].pose.position, object);
  if (!pose) {
    std::ostringstream msg;
    msg << world.map.source() << ": object " << object << " is unreachable from robot " << robot;
    throw Error(msg.str());
  }
  return observe_from(world, world.robots[robot].modality,
                      perturb_pose(observation_pose(world, object, pose->position), world.observation, rng), rng);
}

}  // namespace m2as::envs
