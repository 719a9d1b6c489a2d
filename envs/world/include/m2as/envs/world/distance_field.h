// Shortest-path distance fields of docs/design.md#distances: Dijkstra on the 8-connected traversable
// grid (steps cost 1 and √2) from a set of source cells over the whole grid, so one sweep per
// object gives every robot's path distance to it; paths are extracted by descending the field.
#pragma once

#include <limits>
#include <vector>

#include "m2as/envs/world/nav_grid.h"

namespace m2as::envs {

class DistanceField {
 public:
  static constexpr float kUnreachable = std::numeric_limits<float>::infinity();

  DistanceField() = default;
  DistanceField(int width, int height, std::vector<float> cost)
      : width_(width), height_(height), cost_(std::move(cost)) {}

  int width() const { return width_; }
  int height() const { return height_; }
  /// Path length in cells (multiply by the resolution for metres) from cell `index` to the
  /// nearest source; kUnreachable (+inf) for cells not connected to any source, never 0.
  float at(int index) const { return cost_[index]; }
  /// As at(index); kUnreachable outside the grid.
  float at(const Cell& c) const;
  bool reachable(const Cell& c) const { return at(c) < kUnreachable; }
  const std::vector<float>& values() const { return cost_; }

  /// The cells of a shortest path from `from` to a source, both included, by steepest descent
  /// (the neighbour minimising field + step cost, diagonals only where both orthogonal
  /// neighbours are reachable, as in the sweep). Empty when `from` is unreachable.
  std::vector<Cell> descend(const Cell& from) const;

 private:
  int width_ = 0;
  int height_ = 0;
  std::vector<float> cost_;
};

/// Dijkstra over the traversable cells of `nav` from every cell of `sources` (cell indices) at
/// distance 0. Orthogonal steps cost 1, diagonal steps √2; a diagonal step is allowed only when
/// both orthogonal neighbours it passes are traversable (no cutting of obstacle corners).
/// Sources that are not traversable are ignored (so an empty or blocked source set gives a field
/// unreachable everywhere).
DistanceField compute_distance_field(const NavGrid& nav, const std::vector<int>& sources);

/// One field per source set (a world's objects), sharing the grid's allowed moves.
std::vector<DistanceField> compute_distance_fields(const NavGrid& nav, const std::vector<std::vector<int>>& sources);

}  // namespace m2as::envs
