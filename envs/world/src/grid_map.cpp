// Occupancy grid map of docs/design.md#world.
#include "m2as/envs/world/grid_map.h"

#include <cmath>
#include <sstream>

#include "m2as/core/error.h"

namespace m2as::envs {

GridMap::GridMap(int width, int height, double resolution, Eigen::Vector2d origin, CellState fill)
    : width_(width), height_(height), resolution_(resolution), origin_(std::move(origin)) {
  if (width <= 0 || height <= 0) {
    std::ostringstream msg;
    msg << "grid map: expected a positive size, got " << width << " x " << height << " cells";
    throw Error(msg.str());
  }
  if (!(resolution > 0.0) || !std::isfinite(resolution)) {
    std::ostringstream msg;
    msg << "grid map: expected a positive resolution, got " << resolution;
    throw Error(msg.str());
  }
  cells_.assign(static_cast<size_t>(width) * height, static_cast<uint8_t>(fill));
}

double GridMap::diagonal() const { return std::hypot(width_ * resolution_, height_ * resolution_); }

Cell GridMap::world_to_cell(const Eigen::Vector2d& p) const {
  return {static_cast<int>(std::floor((p.x() - origin_.x()) / resolution_)),
          static_cast<int>(std::floor((p.y() - origin_.y()) / resolution_))};
}

Eigen::Vector2d GridMap::cell_to_world(const Cell& c) const {
  return {origin_.x() + (c.x + 0.5) * resolution_, origin_.y() + (c.y + 0.5) * resolution_};
}

int GridMap::count(CellState s) const {
  int n = 0;
  for (uint8_t v : cells_) n += v == static_cast<uint8_t>(s);
  return n;
}

GridMap grid_map_from_ascii(const std::vector<std::string>& rows, double resolution, Eigen::Vector2d origin) {
  if (rows.empty() || rows[0].empty()) throw Error("ascii map: expected at least one row and column");
  const int h = static_cast<int>(rows.size());
  const int w = static_cast<int>(rows[0].size());
  GridMap map(w, h, resolution, origin);
  for (int r = 0; r < h; ++r) {
    if (static_cast<int>(rows[r].size()) != w) {
      std::ostringstream msg;
      msg << "ascii map: row " << r << " has " << rows[r].size() << " characters, expected " << w;
      throw Error(msg.str());
    }
    for (int x = 0; x < w; ++x) {
      const char ch = rows[r][x];
      CellState s;
      if (ch == '#')
        s = CellState::kOccupied;
      else if (ch == '.')
        s = CellState::kFree;
      else if (ch == '?')
        s = CellState::kUnknown;
      else {
        std::ostringstream msg;
        msg << "ascii map: row " << r << " column " << x << ": expected '#', '.' or '?', got '" << ch << "'";
        throw Error(msg.str());
      }
      map.set(x, h - 1 - r, s);
    }
  }
  map.set_source("ascii map");
  return map;
}

}  // namespace m2as::envs
