// The occupancy grid map of docs/design.md#world: width × height cells of `resolution` metres, the lower left
// corner of cell (0, 0) at `origin` (world frame, metres), each cell free, occupied or unknown.
// Cell (x, y) covers [origin.x + x·res, origin.x + (x+1)·res) × [origin.y + y·res, ...): row
// y = 0 is the bottom of the map (ROS map_server's convention; the image's first row is the top).
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

namespace m2as::envs {

enum class CellState : uint8_t { kFree = 0, kOccupied = 1, kUnknown = 2 };

/// Integer cell coordinates (x = column, y = row from the bottom).
struct Cell {
  int x = 0;
  int y = 0;
  bool operator==(const Cell& o) const { return x == o.x && y == o.y; }
  bool operator!=(const Cell& o) const { return !(*this == o); }
};

class GridMap {
 public:
  GridMap() = default;
  /// A map of `width` × `height` cells all in `fill`. Throws m2as::Error for non-positive sizes
  /// or resolution.
  GridMap(int width, int height, double resolution, Eigen::Vector2d origin = Eigen::Vector2d::Zero(),
          CellState fill = CellState::kFree);

  int width() const { return width_; }
  int height() const { return height_; }
  double resolution() const { return resolution_; }
  const Eigen::Vector2d& origin() const { return origin_; }
  /// Length of the map's diagonal in metres (the default distance normalisation of docs/design.md#world).
  double diagonal() const;

  bool contains(const Cell& c) const { return c.x >= 0 && c.y >= 0 && c.x < width_ && c.y < height_; }
  int index(const Cell& c) const { return c.y * width_ + c.x; }
  Cell cell_of_index(int i) const { return {i % width_, i / width_}; }

  /// The state of a cell inside the map (precondition: contains(c); not checked).
  CellState at(const Cell& c) const { return static_cast<CellState>(cells_[index(c)]); }
  CellState at(int x, int y) const { return at(Cell{x, y}); }
  void set(const Cell& c, CellState s) { cells_[index(c)] = static_cast<uint8_t>(s); }
  void set(int x, int y, CellState s) { set(Cell{x, y}, s); }
  /// Free cells only; outside the map is not free. Unknown is not free.
  bool is_free(const Cell& c) const { return contains(c) && at(c) == CellState::kFree; }

  /// The cell containing world point p (may lie outside the map; check with contains()).
  Cell world_to_cell(const Eigen::Vector2d& p) const;
  /// The world position of a cell's centre.
  Eigen::Vector2d cell_to_world(const Cell& c) const;

  /// Raw cell states, row-major from the bottom row (index = y·width + x), values of CellState.
  const std::vector<uint8_t>& cells() const { return cells_; }
  std::vector<uint8_t>& cells() { return cells_; }

  int count(CellState s) const;

  /// Where the map came from (a YAML path, or "procedural map (seed 7)"), for error messages.
  const std::string& source() const { return source_; }
  void set_source(std::string s) { source_ = std::move(s); }

 private:
  int width_ = 0;
  int height_ = 0;
  double resolution_ = 1.0;
  Eigen::Vector2d origin_ = Eigen::Vector2d::Zero();
  std::vector<uint8_t> cells_;
  std::string source_;
};

/// A map from rows of characters, top row first (as drawn): '#' occupied, '.' free, '?' unknown.
/// For tests and small hand-made maps. Throws m2as::Error for ragged rows or other characters.
GridMap grid_map_from_ascii(const std::vector<std::string>& rows, double resolution = 1.0,
                            Eigen::Vector2d origin = Eigen::Vector2d::Zero());

}  // namespace m2as::envs
