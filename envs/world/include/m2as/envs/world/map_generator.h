// Procedural maps of docs/design.md#maps: rooms by recursive binary splits with walls and a door in
// every split wall, random rectangular and round obstacles, and a guaranteed connected free
// space, all from a seed.
#pragma once

#include <cstdint>

#include <torch/arg.h>
#include "m2as/envs/world/grid_map.h"

namespace m2as::envs {

/// Example: `generate_map(MapGeneratorOptions().width(10).height(6).obstacles(4), 7)`.
struct MapGeneratorOptions {
  /// Map size in metres (x). The grid has round(width / resolution) columns.
  TORCH_ARG(double, width) = 8.0;
  /// Map size in metres (y).
  TORCH_ARG(double, height) = 8.0;
  /// Metres per cell.
  TORCH_ARG(double, resolution) = 0.05;
  /// Thickness of the outer and inner walls, metres.
  TORCH_ARG(double, wall_thickness) = 0.1;
  /// A room is split in two while both halves would be at least this wide (metres); 0 or a
  /// size larger than half the map gives a single room.
  TORCH_ARG(double, min_room_size) = 2.5;
  /// Width of the door in every inner wall, metres.
  TORCH_ARG(double, door_width) = 0.8;
  /// Number of obstacles to try to place (some may be dropped when they do not fit).
  TORCH_ARG(int, obstacles) = 6;
  /// Obstacle size range (side of a rectangle, diameter of a disc), metres.
  TORCH_ARG(double, obstacle_min_size) = 0.2;
  TORCH_ARG(double, obstacle_max_size) = 0.6;
  /// Probability of an obstacle being round (else a rotated rectangle).
  TORCH_ARG(double, round_obstacle_fraction) = 0.5;
  /// Free space is made connected for a robot of this radius: only the largest traversable
  /// component (and the free cells within this radius of it) stays free, the rest becomes
  /// occupied; obstacles keep 2 robot radii + 1 cell away from doors.
  TORCH_ARG(double, robot_radius) = 0.1;
};

/// A map from the options and a seed; the same (options, seed) gives the same map. Walls and
/// obstacles are occupied, everything else free (no unknown cells). Throws m2as::Error naming
/// the key for bad sizes, and when no traversable space remains.
GridMap generate_map(const MapGeneratorOptions& options, uint64_t seed);

}  // namespace m2as::envs
