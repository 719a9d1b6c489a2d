// Camera, lidar and proximity sensor models of docs/design.md#world, by ray casting.
#include "m2as/envs/world/sensors.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

#include "m2as/core/error.h"

namespace m2as {
template <>
const EnumNames<envs::CameraShading>& enum_names<envs::CameraShading>() {
  static const EnumNames<envs::CameraShading> n{{envs::CameraShading::kFlat, "flat"},
                                                {envs::CameraShading::kSurfaceDistance, "surface_distance"},
                                                {envs::CameraShading::kLambert, "lambert"}};
  return n;
}
}  // namespace m2as

namespace m2as::envs {
namespace {

float clamp01(double v) { return static_cast<float>(std::min(1.0, std::max(0.0, v))); }

double noisy(double v, double sd, Rng& rng) {
  // Always draw, so the stream does not depend on the scene or on sd.
  const double n = rng.normal();
  return v + sd * n;
}

std::vector<double> even_angles(int beams, double fov) {
  std::vector<double> a(beams);
  for (int i = 0; i < beams; ++i) a[i] = -0.5 * fov + fov * (i + 0.5) / beams;
  return a;
}

std::vector<double> camera_angles(const CameraOptions& o) {
  const int w = o.width();
  const double f = 0.5 * w / std::tan(0.5 * o.fov());
  std::vector<double> a(w);
  for (int i = 0; i < w; ++i) {
    const double u = (i + 0.5) - 0.5 * w;  // < 0 on the left
    a[i] = std::atan(-u / f);
  }
  return a;
}

std::vector<RayHit> cast_all(const std::vector<double>& angles, double max_range, const Scene& scene,
                             const Pose2& pose) {
  std::vector<RayHit> hits;
  hits.reserve(angles.size());
  for (double a : angles) hits.push_back(cast_ray(scene, pose.position, direction(pose.heading + a), max_range));
  return hits;
}

[[noreturn]] void bad(const std::string& where, const std::string& key, const std::string& expected, double got) {
  throw key_error(where, "sensors." + key, expected, got);
}

}  // namespace

int SensorOptions::dim(Modality m) const {
  switch (m) {
    case Modality::kCamera:
      return camera().dim();
    case Modality::kLidar:
      return lidar().dim();
    case Modality::kProximity:
      return proximity().dim();
  }
  return 0;
}

double SensorOptions::max_range(Modality m) const {
  switch (m) {
    case Modality::kCamera:
      return camera().max_range();
    case Modality::kLidar:
      return lidar().max_range();
    case Modality::kProximity:
      return proximity().max_range();
  }
  return 0.0;
}

void SensorOptions::validate(const std::string& where) const {
  const auto& c = camera();
  if (c.width() < 1) bad(where, "camera.width", "a positive integer", c.width());
  if (!(c.fov() > 0.0 && c.fov() < kPi)) bad(where, "camera.fov", "an angle in (0, pi) radians", c.fov());
  if (!(c.max_range() > 0.0)) bad(where, "camera.max_range", "a positive number", c.max_range());
  if (!(c.attenuation() >= 0.0)) bad(where, "camera.attenuation", "a number >= 0", c.attenuation());
  if (!(c.ambient() >= 0.0 && c.ambient() <= 1.0)) bad(where, "camera.ambient", "a number in [0, 1]", c.ambient());
  if (!(c.noise() >= 0.0)) bad(where, "camera.noise", "a number >= 0", c.noise());
  for (int k = 0; k < 3; ++k) {
    if (!(c.wall_colour()[k] >= 0.0 && c.wall_colour()[k] <= 1.0))
      bad(where, "camera.wall_colour", "RGB values in [0, 1]", c.wall_colour()[k]);
    if (!(c.background()[k] >= 0.0 && c.background()[k] <= 1.0))
      bad(where, "camera.background", "RGB values in [0, 1]", c.background()[k]);
  }
  const auto& l = lidar();
  if (l.beams() < 1) bad(where, "lidar.beams", "a positive integer", l.beams());
  if (!(l.fov() > 0.0 && l.fov() <= 2.0 * kPi)) bad(where, "lidar.fov", "an angle in (0, 2 pi] radians", l.fov());
  if (!(l.max_range() > 0.0)) bad(where, "lidar.max_range", "a positive number", l.max_range());
  if (!(l.noise() >= 0.0)) bad(where, "lidar.noise", "a number >= 0", l.noise());
  const auto& p = proximity();
  if (p.beams() < 1) bad(where, "proximity.beams", "a positive integer", p.beams());
  if (!(p.fov() > 0.0 && p.fov() <= 2.0 * kPi)) bad(where, "proximity.fov", "an angle in (0, 2 pi] radians", p.fov());
  if (!(p.max_range() > 0.0)) bad(where, "proximity.max_range", "a positive number", p.max_range());
  if (!(p.wall_reflectivity() >= 0.0 && p.wall_reflectivity() <= 1.0))
    bad(where, "proximity.wall_reflectivity", "a number in [0, 1]", p.wall_reflectivity());
  if (!(p.no_hit() >= 0.0 && p.no_hit() <= 1.0)) bad(where, "proximity.no_hit", "a number in [0, 1]", p.no_hit());
  if (!(p.noise() >= 0.0)) bad(where, "proximity.noise", "a number >= 0", p.noise());
}

std::vector<double> beam_angles(const SensorOptions& options, Modality m) {
  switch (m) {
    case Modality::kCamera:
      return camera_angles(options.camera());
    case Modality::kLidar:
      return even_angles(options.lidar().beams(), options.lidar().fov());
    case Modality::kProximity:
      return even_angles(options.proximity().beams(), options.proximity().fov());
  }
  return {};
}

std::vector<RayHit> cast_beams(const SensorOptions& options, Modality m, const Scene& scene, const Pose2& pose) {
  return cast_all(beam_angles(options, m), options.max_range(m), scene, pose);
}

std::vector<float> sense_camera(const CameraOptions& o, const Scene& scene, const Pose2& pose, Rng& rng) {
  const auto angles = camera_angles(o);
  const auto hits = cast_all(angles, o.max_range(), scene, pose);
  std::vector<float> out(3 * hits.size());
  for (size_t i = 0; i < hits.size(); ++i) {
    const RayHit& h = hits[i];
    Eigen::Vector3d colour = o.background();
    if (h.kind != HitKind::kNone) {
      const bool is_object = h.kind == HitKind::kObject;
      const Eigen::Vector3d albedo = is_object ? scene.classes.rgb(scene.objects[h.object].class_id) : o.wall_colour();
      double shade = 1.0;
      switch (o.shading()) {
        case CameraShading::kFlat:
          break;
        case CameraShading::kSurfaceDistance: {
          const double d = is_object ? (scene.objects[h.object].position - pose.position).norm() : h.distance;
          shade = std::exp(-o.attenuation() * d);
          break;
        }
        case CameraShading::kLambert: {
          const Eigen::Vector2d dir = direction(pose.heading + angles[i]);
          const double cosine = std::max(0.0, -dir.dot(h.normal));
          shade = std::exp(-o.attenuation() * h.distance) * (o.ambient() + (1.0 - o.ambient()) * cosine);
          break;
        }
      }
      colour = albedo * shade;
    }
    for (int k = 0; k < 3; ++k) out[3 * i + k] = clamp01(noisy(colour[k], o.noise(), rng));
  }
  return out;
}

std::vector<float> sense_lidar(const LidarOptions& o, const Scene& scene, const Pose2& pose, Rng& rng) {
  const auto hits = cast_all(even_angles(o.beams(), o.fov()), o.max_range(), scene, pose);
  std::vector<float> out(hits.size());
  for (size_t i = 0; i < hits.size(); ++i) {
    const double r = hits[i].kind == HitKind::kNone ? 1.0 : hits[i].distance / o.max_range();
    out[i] = clamp01(noisy(r, o.noise(), rng));
  }
  return out;
}

std::vector<float> sense_proximity(const ProximityOptions& o, const Scene& scene, const Pose2& pose, Rng& rng) {
  const auto hits = cast_all(even_angles(o.beams(), o.fov()), o.max_range(), scene, pose);
  std::vector<float> out(hits.size());
  // A noisy material's reflectivity is drawn once per object and reading (docs/design.md#distractor); a world
  // without one draws nothing more, so its readings stay what they were.
  std::map<int, double> drawn;
  auto reflectivity = [&](int object) {
    const int c = scene.objects[object].class_id;
    const double s = scene.classes.spread(c);
    if (s <= 0.0) return scene.classes.reflectivity(c);
    const auto it = drawn.find(object);
    if (it != drawn.end()) return it->second;
    const double r = scene.classes.reflectivity(c);
    return drawn[object] = rng.uniform(r - s, r + s);
  };
  for (size_t i = 0; i < hits.size(); ++i) {
    const RayHit& h = hits[i];
    double v = o.no_hit();
    if (h.kind == HitKind::kWall) v = o.wall_reflectivity();
    if (h.kind == HitKind::kObject) v = reflectivity(h.object);
    out[i] = clamp01(noisy(v, o.noise(), rng));
  }
  return out;
}

std::vector<float> sense(const SensorOptions& options, Modality m, const Scene& scene, const Pose2& pose, Rng& rng) {
  switch (m) {
    case Modality::kCamera:
      return sense_camera(options.camera(), scene, pose, rng);
    case Modality::kLidar:
      return sense_lidar(options.lidar(), scene, pose, rng);
    case Modality::kProximity:
      return sense_proximity(options.proximity(), scene, pose, rng);
  }
  return {};
}

}  // namespace m2as::envs
