// Seeded object and robot placement in reachable free space (docs/design.md#objects).
#include "m2as/envs/world/placement.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

#include "m2as/core/error.h"

namespace m2as::envs {
namespace {

/// Whether the ray from cell i's centre towards object n's centre meets object n first.
bool in_sight(const NavGrid& nav, const Scene& scene, int object, int i) {
  const Eigen::Vector2d centre = scene.objects[object].position;
  const Eigen::Vector2d p = nav.cell_to_world(nav.cell_of_index(i));
  const Eigen::Vector2d to = centre - p;
  const double d = to.norm();
  if (d <= 0.0) return false;
  const RayHit hit = cast_ray(scene, p, to / d, d);
  return hit.kind == HitKind::kObject && hit.object == object;
}

/// The common label of the components holding a viewpoint of each object (`views`), the largest
/// such component; 0 if there is none.
int common_component(const Components& comps, const std::vector<std::vector<int>>& views) {
  std::set<int> common;
  for (size_t n = 0; n < views.size(); ++n) {
    std::set<int> labels;
    for (int i : views[n])
      if (comps.labels[i] > 0) labels.insert(comps.labels[i]);
    if (n == 0) {
      common = labels;
    } else {
      std::set<int> both;
      for (int l : labels)
        if (common.count(l)) both.insert(l);
      common.swap(both);
    }
    if (common.empty()) return 0;
  }
  int best = 0;
  for (int l : common)
    if (best == 0 || comps.sizes[l] > comps.sizes[best]) best = l;
  return best;
}

}  // namespace

std::vector<int> viewpoints_of(const NavGrid& nav, const Scene& scene, int object, double standoff) {
  const Eigen::Vector2d centre = scene.objects.at(object).position;
  std::vector<int> out;
  for (int i : standoff_ring(nav, centre, standoff))
    if (in_sight(nav, scene, object, i)) out.push_back(i);
  return out;
}

PlacedObjects place_objects(const GridMap& map, double robot_radius, const ClassTable& classes, const ObjectOptions& o,
                            double standoff, Rng& rng) {
  PlacedObjects out;
  out.nav = make_nav_grid(map, robot_radius);
  const double res = map.resolution();
  const double half_diag = res * std::sqrt(0.5);
  const std::string where = (map.source().empty() ? std::string("map") : map.source());

  // Candidate centre cells: enough clearance for the smallest object.
  const double smallest = std::min(o.size_min(), o.size_min() * o.edgy_size_scale());
  std::vector<int> candidates;
  for (int i = 0; i < map.width() * map.height(); ++i)
    if (out.nav.clearance[i] - half_diag >= smallest + o.wall_clearance()) candidates.push_back(i);

  NavGrid nav_all = out.nav;
  for (int n = 0; n < o.count(); ++n) {
    Object obj;
    obj.class_id = o.class_ids().empty() ? static_cast<int>(rng.uniform_int(classes.size())) : o.class_ids()[n];
    const Shape shape = classes.shape(obj.class_id);
    const double base = rng.uniform(o.size_min(), o.size_max());
    obj.size = shape == Shape::kRound ? base : base * o.edgy_size_scale();
    obj.orientation = rng.uniform(0.0, 0.5 * kPi);
    const double bound = bounding_radius(obj, shape);
    bool placed = false;
    for (int attempt = 0; attempt < o.max_attempts() && !candidates.empty(); ++attempt) {
      const int cell = candidates[rng.uniform_int(candidates.size())];
      const double jx = rng.uniform(), jy = rng.uniform();
      if (out.nav.clearance[cell] - half_diag < bound + o.wall_clearance()) continue;
      const Cell c = out.nav.cell_of_index(cell);
      obj.position = map.origin() + Eigen::Vector2d((c.x + jx) * res, (c.y + jy) * res);
      bool clear = true;
      for (const Object& other : out.objects) {
        const double need = bound + bounding_radius(other, classes.shape(other.class_id)) + o.object_clearance();
        clear = clear && (obj.position - other.position).norm() >= need;
      }
      if (!clear) continue;
      // Cheap test first: the object's own ring must touch traversable space at all.
      if (standoff_ring(nav_all, obj.position, standoff).empty()) continue;
      NavGrid nav_try = nav_all;
      block_object(nav_try, obj, shape);
      out.objects.push_back(obj);
      // The placed objects' viewpoints can only be lost: the new object blocks cells or the
      // view. Filtering the old lists gives viewpoints_of on the new grid and scene exactly.
      const Scene scene{map, out.objects, classes};
      std::vector<std::vector<int>> views(out.objects.size());
      for (size_t m = 0; m + 1 < out.objects.size(); ++m)
        for (int i : out.viewpoints[m])
          if (nav_try.traversable[i] && in_sight(nav_try, scene, static_cast<int>(m), i)) views[m].push_back(i);
      views.back() = viewpoints_of(nav_try, scene, n, standoff);
      Components comps = connected_components(nav_try.traversable, nav_try.width, nav_try.height);
      const int main = common_component(comps, views);
      if (main == 0) {
        out.objects.pop_back();
        continue;
      }
      out.viewpoints = std::move(views);
      nav_all = std::move(nav_try);
      out.components = std::move(comps);
      out.main_component = main;
      placed = true;
      break;
    }
    if (!placed) {
      std::ostringstream msg;
      msg << where << ": key 'objects.count': no room for " << o.count() << " objects: object " << n
          << " did not fit after " << o.max_attempts() << " draws (clearances: walls " << o.wall_clearance()
          << " m, objects " << o.object_clearance() << " m, standoff " << standoff
          << " m reachable and in sight); lower objects.count or the clearances, or use a larger map";
      throw Error(msg.str());
    }
  }
  out.nav = std::move(nav_all);
  if (out.objects.empty()) {
    out.components = connected_components(out.nav.traversable, out.nav.width, out.nav.height);
    out.main_component = out.components.largest();
  }
  return out;
}

std::vector<Robot> place_robots(const PlacedObjects& placed, const ClassTable& classes, const RobotOptions& o, Rng& rng,
                                const std::string& map_source) {
  const NavGrid& nav = placed.nav;
  std::vector<int> candidates;
  for (int i = 0; i < nav.width * nav.height; ++i)
    if (placed.main_component > 0 && placed.components.labels[i] == placed.main_component) candidates.push_back(i);
  std::vector<Robot> robots;
  for (size_t k = 0; k < o.modalities().size(); ++k) {
    Robot robot;
    robot.modality = o.modalities()[k];
    bool ok = false;
    for (int attempt = 0; attempt < o.max_attempts() && !candidates.empty(); ++attempt) {
      const int cell = candidates[rng.uniform_int(candidates.size())];
      const double heading = rng.uniform(-kPi, kPi);
      const Eigen::Vector2d p = nav.cell_to_world(nav.cell_of_index(cell));
      bool clear = true;
      for (const Object& obj : placed.objects)
        clear = clear && (p - obj.position).norm() - bounding_radius(obj, classes.shape(obj.class_id)) >=
                             o.radius() + o.object_clearance();
      for (const Robot& other : robots)
        clear = clear && (p - other.pose.position).norm() >= 2.0 * o.radius() + o.robot_clearance();
      if (!clear) continue;
      robot.pose.position = p;
      robot.pose.heading = heading;
      ok = true;
      break;
    }
    if (!ok) {
      std::ostringstream msg;
      msg << (map_source.empty() ? std::string("map") : map_source) << ": key 'robots.modalities': no room for "
          << o.modalities().size() << " robots: robot " << k << " did not fit after " << o.max_attempts()
          << " draws in the space reachable from the objects";
      throw Error(msg.str());
    }
    robots.push_back(robot);
  }
  return robots;
}

}  // namespace m2as::envs
