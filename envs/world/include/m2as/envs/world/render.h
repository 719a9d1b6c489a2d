// Top-down rendering of the world of docs/design.md#rendering (OpenCV): the map (free white,
// occupied dark, unknown grey), objects drawn by class (fill = class colour, round = circle,
// edgy = rotated square, hatched when the material is shiny), robots coloured by modality with
// their sensor rays, path polylines, per-object labels and class-probability bars, a legend.
// One function renders one frame; the episode renderer calls it per step with the paths
// travelled so far and the beliefs of the moment.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <torch/arg.h>
#include "m2as/core/image.h"  // write_image: frames and maps as PNG
#include "m2as/envs/world/world.h"

namespace m2as::envs {

/// An 8-bit colour, red first.
using Rgb = std::array<uint8_t, 3>;

/// camera blue, lidar orange, proximity purple.
Rgb modality_colour(Modality m);
/// The class's colour of the table (RGB in [0, 1] scaled to 0..255).
Rgb class_colour(const ClassTable& classes, int class_id);
/// The colour of class `class_id` in the class-belief bars and their legend: a fixed palette of
/// 10 distinct colours (cycled), not the object's own colour (classes share colours by design).
Rgb belief_colour(int class_id);

/// Example: `RenderOptions().width(800).paths({path}).object_labels(names)`.
struct RenderOptions {
  /// Image width in pixels, legend included (>= 200).
  TORCH_ARG(int, width) = 1000;
  /// Image height in pixels; 0: from the map's aspect ratio (at least the legend's height).
  TORCH_ARG(int, height) = 0;
  /// Width of the legend panel on the right, pixels; 0: no legend.
  TORCH_ARG(int, legend_width) = 250;
  /// Show only the bounding box of the known (free or occupied) cells, the objects and the
  /// robots, plus `margin` metres: SLAM maps are mostly unknown space.
  TORCH_ARG(bool, crop_to_known) = true;
  TORCH_ARG(double, margin) = 0.3;
  /// Per robot (index k): the pose its sensor rays (cast_beams of its modality) are drawn from,
  /// std::nullopt for none; shorter than the robot list: the rest have none.
  TORCH_ARG(std::vector<std::optional<Pose2>>, sensor_poses) = {};
  /// Draw every n-th beam of a sensor (1: all).
  TORCH_ARG(int, ray_stride) = 2;
  /// Polylines in world coordinates (metres), e.g. the paths the robots travelled.
  TORCH_ARG(std::vector<std::vector<Eigen::Vector2d>>, paths) = {};
  /// Colour of path i; missing entries: the modality colour of robot i (when there is one),
  /// else dark grey.
  TORCH_ARG(std::vector<Rgb>, path_colours) = {};
  /// Per object: a short text drawn above it (empty strings, or a shorter list: none).
  TORCH_ARG(std::vector<std::string>, object_labels) = {};
  /// Per object: class probabilities (one per class of the table; an empty vector: none),
  /// drawn as a small bar chart beside the object, each bar in the class's belief_colour().
  TORCH_ARG(std::vector<std::vector<double>>, object_probabilities) = {};
  /// Text at the top of the legend (up to two lines, split at '\n').
  TORCH_ARG(std::string, title) = "";
  /// A material whose reflectivity is at least this is drawn hatched (shiny).
  TORCH_ARG(double, shiny_threshold) = 0.5;

 public:
  /// Throws m2as::Error for sizes out of range or per-object lists longer than the objects.
  void validate(const World& world) const;
};

/// Where render_world puts world points: pixel = (x0 + (x − min.x) · scale, y0 + (max.y − y) ·
/// scale), y pointing down in the image.
struct RenderTransform {
  Eigen::Vector2d min = Eigen::Vector2d::Zero(), max = Eigen::Vector2d::Zero();
  double scale = 1.0;  // pixels per metre
  double x0 = 0.0, y0 = 0.0;
  int width = 0, height = 0;  // of the whole image
  cv::Point2d to_pixel(const Eigen::Vector2d& p) const {
    return {x0 + (p.x() - min.x()) * scale, y0 + (max.y() - p.y()) * scale};
  }
};
RenderTransform render_transform(const World& world, const RenderOptions& options);

/// The frame (8-bit BGR, as OpenCV writes it) of size options.width × (options.height or the
/// aspect ratio's). Throws m2as::Error for bad options.
cv::Mat render_world(const World& world, const RenderOptions& options = {});

/// A view of the world at its start, for `m2as render-world`: each robot's shortest path to its
/// nearest reachable object (path_to_object), its sensor rays from the observation pose at the
/// path's end, and each object labelled with its index and class id. Fields of `base` that
/// these do not set are kept.
RenderOptions approach_nearest_view(const World& world, RenderOptions base = {});

}  // namespace m2as::envs
