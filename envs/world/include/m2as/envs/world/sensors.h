// The three sensor models of docs/design.md#notation / §4, by 2D ray casting from an observation pose. Each
// reading is a flat float vector with every value in [0, 1]; default sizes are docs/design.md#notation's D_m:
// camera 32 px × RGB = 96, lidar 64, proximity 64.
//
// Attribute isolation (the identifiability table of docs/design.md#world needs it):
// - lidar reads only geometry (ranges): an object's colour and material have exactly no effect;
// - proximity reads the reflectivity of the surface each beam hits, unshaded (no dependence on
//   the hit angle or range): colour has no effect, shape only through which beams hit the
//   object (its silhouette, unavoidable);
// - camera reads the colour of the surface each pixel's ray hits, shaded by default flat per
//   surface (CameraShading::kSurfaceDistance: one brightness per object from the distance of
//   its centre, so the shading does not trace the surface's profile): material has no effect,
//   shape only through the silhouette. CameraShading::kLambert (shade by the angle between ray
//   and normal) is offered for realism but reveals shape to the camera.
// Noise: one Gaussian draw per output value whatever is hit, so two scenes that differ in one
// attribute, read with equal Rng states, differ only where the attribute shows.
#pragma once

#include <Eigen/Core>

#include <vector>

#include <torch/arg.h>
#include "m2as/core/enum_names.h"
#include "m2as/envs/world/geometry.h"
#include "m2as/envs/world/modality.h"
#include "m2as/envs/world/ray_cast.h"
#include "m2as/envs/world/rng.h"

namespace m2as::envs {

enum class CameraShading {
  /// Every surface its plain colour.
  kFlat,
  /// Objects shaded by exp(−attenuation · distance to the object's centre), one value per
  /// object; walls by exp(−attenuation · hit distance). The default.
  kSurfaceDistance,
  /// exp(−attenuation · hit distance) · (ambient + (1 − ambient) · cos(angle of incidence)).
  kLambert,
};
}  // namespace m2as::envs

namespace m2as {
/// flat, surface_distance, lambert.
template <>
const EnumNames<envs::CameraShading>& enum_names<envs::CameraShading>();
}  // namespace m2as

namespace m2as::envs {

/// A 1D pinhole camera: `width` pixels over the horizontal field of view, RGB each.
/// Output layout: pixel-major [p0.r, p0.g, p0.b, p1.r, ...], pixel 0 the leftmost (looking
/// +fov/2 from the heading), as an image is drawn.
struct CameraOptions {
  /// Number of pixels W (output size 3·W).
  TORCH_ARG(int, width) = 32;
  /// Horizontal field of view, radians.
  TORCH_ARG(double, fov) = kPi / 3.0;
  /// Surfaces further than this (metres) are not seen: the pixel shows the background.
  TORCH_ARG(double, max_range) = 5.0;
  TORCH_ARG(CameraShading, shading) = CameraShading::kSurfaceDistance;
  /// Per metre, for the distance shading.
  TORCH_ARG(double, attenuation) = 0.15;
  /// Ambient share of the Lambertian shading.
  TORCH_ARG(double, ambient) = 0.3;
  TORCH_ARG(Eigen::Vector3d, wall_colour) = Eigen::Vector3d(0.5, 0.5, 0.5);
  /// Colour of a pixel whose ray hits nothing.
  TORCH_ARG(Eigen::Vector3d, background) = Eigen::Vector3d(0.0, 0.0, 0.0);
  /// Standard deviation of the Gaussian noise added to every value (then clamped to [0, 1]).
  TORCH_ARG(double, noise) = 0.02;

 public:
  int dim() const { return 3 * width(); }
};

/// A planar range finder: `beams` beams evenly over the field of view, ranges / max_range.
/// Output order: beam 0 at −fov/2 (the right), increasing counter-clockwise (ROS LaserScan
/// order). A beam that hits nothing reads 1.
///
/// The defaults (0.5 rad ≈ 29°, 1 m) focus the beams on the object seen from the standoff (an
/// object of radius 0.14 m at 0.6 m spans ≈ 27°), so its range profile — curved for a
/// cylinder, flat faces and corners for a cube — and not the walls behind dominates the
/// reading. Measured with an MLP probe (256-128, 4 800 training readings from the default
/// world, test on other worlds): the lidar tells the cube from the cylinders 92 % of the time
/// and the three cylinders apart at chance (camera: green from red 100 %, red classes at
/// chance; proximity: shiny from matte 100 %, matte classes at chance). A 60° fov with a 3 m
/// range gave 53 % (with pose noise 0.02 m / 0.03 rad).
struct LidarOptions {
  TORCH_ARG(int, beams) = 64;
  TORCH_ARG(double, fov) = 0.5;
  TORCH_ARG(double, max_range) = 1.0;
  /// Standard deviation of the noise on the normalised range.
  TORCH_ARG(double, noise) = 0.01;

 public:
  int dim() const { return beams(); }
};

/// Reflectivity sensor: `beams` beams as the lidar's, each reading the reflectivity of the
/// surface it hits (the material's, or wall_reflectivity), unshaded.
struct ProximityOptions {
  TORCH_ARG(int, beams) = 64;
  TORCH_ARG(double, fov) = kPi / 3.0;
  TORCH_ARG(double, max_range) = 1.5;
  TORCH_ARG(double, wall_reflectivity) = 0.5;
  /// Value of a beam that hits nothing within max_range.
  TORCH_ARG(double, no_hit) = 0.0;
  TORCH_ARG(double, noise) = 0.02;

 public:
  int dim() const { return beams(); }
};

struct SensorOptions {
  TORCH_ARG(CameraOptions, camera);
  TORCH_ARG(LidarOptions, lidar);
  TORCH_ARG(ProximityOptions, proximity);

 public:
  /// D_m of a modality: 3·width, beams, beams.
  int dim(Modality m) const;
  double max_range(Modality m) const;
  /// Throws m2as::Error naming `where` and the key (e.g. "sensors.lidar.beams") for sizes < 1,
  /// a field of view outside (0, 2π] (camera: (0, π)), non-positive ranges, negative noise,
  /// values outside [0, 1].
  void validate(const std::string& where) const;
};

/// The ray angles of a modality relative to the heading, in output order (camera: pinhole,
/// atan of the pixel centre over the focal length; lidar, proximity: even over the fov).
std::vector<double> beam_angles(const SensorOptions& options, Modality m);

/// The first hit of every ray of a modality from `pose`, in output order (for rendering).
std::vector<RayHit> cast_beams(const SensorOptions& options, Modality m, const Scene& scene, const Pose2& pose);

std::vector<float> sense_camera(const CameraOptions& options, const Scene& scene, const Pose2& pose, Rng& rng);
std::vector<float> sense_lidar(const LidarOptions& options, const Scene& scene, const Pose2& pose, Rng& rng);
std::vector<float> sense_proximity(const ProximityOptions& options, const Scene& scene, const Pose2& pose, Rng& rng);
/// The reading of modality m (dispatches to the three above).
std::vector<float> sense(const SensorOptions& options, Modality m, const Scene& scene, const Pose2& pose, Rng& rng);

}  // namespace m2as::envs
