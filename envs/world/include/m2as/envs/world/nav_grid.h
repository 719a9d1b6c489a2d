// Where a robot can drive (docs/design.md#distances): the free cells of the map, obstacles inflated by
// the robot radius, objects blocked likewise; connected components of that space; and the
// standoff ring of an object, the cells where a robot stops to observe it.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <vector>

#include "m2as/envs/world/grid_map.h"
#include "m2as/envs/world/objects.h"

namespace m2as::envs {

/// The traversable cells of a map for a disc robot. Cell geometry as the map's.
struct NavGrid {
  int width = 0;
  int height = 0;
  double resolution = 1.0;
  Eigen::Vector2d origin = Eigen::Vector2d::Zero();
  double robot_radius = 0.0;
  /// Per cell: distance in metres from the cell centre to the nearest non-free cell, measured
  /// centre to centre minus half a cell (≈ to that cell's edge); outside the map counts as
  /// non-free; 0 for non-free cells.
  std::vector<float> clearance;
  /// Per cell: 1 if a robot centred on this cell is clear of walls (clearance > robot_radius)
  /// and of every blocked object, else 0.
  std::vector<uint8_t> traversable;

  bool contains(const Cell& c) const { return c.x >= 0 && c.y >= 0 && c.x < width && c.y < height; }
  int index(const Cell& c) const { return c.y * width + c.x; }
  Cell cell_of_index(int i) const { return {i % width, i / width}; }
  bool is_traversable(const Cell& c) const { return contains(c) && traversable[index(c)] != 0; }
  Cell world_to_cell(const Eigen::Vector2d& p) const;
  Eigen::Vector2d cell_to_world(const Cell& c) const;
  int count_traversable() const;
};

/// The traversable cells of `map` for a robot of `robot_radius` metres (>= 0): a free cell whose
/// clearance exceeds the radius. Unknown cells are not free. With radius 0 every free cell is
/// traversable; a gap of one free cell between walls closes for any radius >= half a cell.
NavGrid make_nav_grid(const GridMap& map, double robot_radius);

/// Marks as not traversable every cell whose centre is closer than robot_radius + half a cell to
/// the object's boundary (the same half-cell convention as for walls): objects are obstacles for
/// driving.
void block_object(NavGrid& nav, const Object& object, Shape shape);

/// Connected components (8-connected) of a cell mask (nonzero = inside).
struct Components {
  /// Per cell: 0 outside the mask, else the component label 1..count.
  std::vector<int> labels;
  /// sizes[label] = number of cells; sizes[0] = 0.
  std::vector<int> sizes;
  int count() const { return static_cast<int>(sizes.size()) - 1; }
  /// Label of the largest component (the lowest label among equals), 0 if there is none.
  int largest() const;
};
Components connected_components(const std::vector<uint8_t>& mask, int width, int height);

/// Traversable cells whose centre lies within half a cell diagonal (res·√2/2) of the circle of
/// radius `standoff` around `centre`: the cells where a robot stops, `standoff` metres from an
/// object's centre, to observe it. Cell indices in increasing order.
std::vector<int> standoff_ring(const NavGrid& nav, const Eigen::Vector2d& centre, double standoff);

}  // namespace m2as::envs
