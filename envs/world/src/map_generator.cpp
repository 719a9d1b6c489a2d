// Procedural rooms-and-obstacles maps (docs/design.md#maps).
#include "m2as/envs/world/map_generator.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <vector>

#include "m2as/core/error.h"
#include "m2as/envs/world/geometry.h"
#include "m2as/envs/world/nav_grid.h"
#include "m2as/envs/world/rng.h"

namespace m2as::envs {
namespace {

struct Rect {  // cells [x0, x1) × [y0, y1)
  int x0, y0, x1, y1;
  bool intersects(const Rect& o) const { return x0 < o.x1 && o.x0 < x1 && y0 < o.y1 && o.y0 < y1; }
};

void fill(GridMap& map, const Rect& r, CellState s) {
  for (int y = std::max(r.y0, 0); y < std::min(r.y1, map.height()); ++y)
    for (int x = std::max(r.x0, 0); x < std::min(r.x1, map.width()); ++x) map.set(x, y, s);
}

[[noreturn]] void bad(const std::string& key, const std::string& expected, double got) {
  throw key_error("procedural map", "map.generator." + key, expected, got);
}

void validate(const MapGeneratorOptions& o) {
  if (!(o.resolution() > 0.0)) bad("resolution", "a positive number", o.resolution());
  if (!(o.width() >= 10 * o.resolution())) bad("width", "at least 10 cells (10 x resolution metres)", o.width());
  if (!(o.height() >= 10 * o.resolution())) bad("height", "at least 10 cells (10 x resolution metres)", o.height());
  if (!(o.wall_thickness() > 0.0)) bad("wall_thickness", "a positive number", o.wall_thickness());
  if (!(o.min_room_size() >= 0.0)) bad("min_room_size", "a number >= 0", o.min_room_size());
  if (!(o.robot_radius() >= 0.0)) bad("robot_radius", "a number >= 0", o.robot_radius());
  if (!(o.door_width() > 2.0 * o.robot_radius() + o.resolution()))
    bad("door_width", "a width above 2 x robot_radius + one cell", o.door_width());
  if (o.obstacles() < 0) bad("obstacles", "a number >= 0", o.obstacles());
  if (!(o.obstacle_min_size() > 0.0)) bad("obstacle_min_size", "a positive number", o.obstacle_min_size());
  if (!(o.obstacle_max_size() >= o.obstacle_min_size()))
    bad("obstacle_max_size", "a number >= obstacle_min_size", o.obstacle_max_size());
  if (!(o.round_obstacle_fraction() >= 0.0 && o.round_obstacle_fraction() <= 1.0))
    bad("round_obstacle_fraction", "a number in [0, 1]", o.round_obstacle_fraction());
}

// Rooms: recursive binary splits of the inner area (walls `t` cells thick); each split wall gets one door; a wall
// may not be placed where it would touch an existing door (within `margin` cells). Returns the doors.
std::vector<Rect> add_rooms(GridMap& map, int t, int min_room, int door, int margin, Rng& rng) {
  std::vector<Rect> doors;
  std::function<void(const Rect&)> split = [&](const Rect& r) {
    if (min_room <= 0) return;
    const int w = r.x1 - r.x0, h = r.y1 - r.y0;
    const bool can_v = w >= 2 * min_room + t;  // a vertical wall (splits x)
    const bool can_h = h >= 2 * min_room + t;
    if (!can_v && !can_h) return;
    bool vertical = can_v;
    if (can_v && can_h) vertical = w > h ? true : (h > w ? false : rng.uniform() < 0.5);
    const int span = vertical ? w : h;
    const int length = vertical ? h : w;
    for (int attempt = 0; attempt < 20; ++attempt) {
      const int pos =
          (vertical ? r.x0 : r.y0) + min_room + static_cast<int>(rng.uniform_int(span - 2 * min_room - t + 1));
      const Rect wall = vertical ? Rect{pos, r.y0, pos + t, r.y1} : Rect{r.x0, pos, r.x1, pos + t};
      const Rect keep_off = vertical ? Rect{pos - margin, r.y0 - 1, pos + t + margin, r.y1 + 1}
                                     : Rect{r.x0 - 1, pos - margin, r.x1 + 1, pos + t + margin};
      bool blocks = false;
      for (const Rect& d : doors) blocks = blocks || keep_off.intersects(d);
      if (blocks) continue;
      fill(map, wall, CellState::kOccupied);
      const int dw = std::min(door, length);
      const int start = (vertical ? r.y0 : r.x0) + static_cast<int>(rng.uniform_int(length - dw + 1));
      const Rect opening = vertical ? Rect{pos, start, pos + t, start + dw} : Rect{start, pos, start + dw, pos + t};
      fill(map, opening, CellState::kFree);
      doors.push_back(opening);
      if (vertical) {
        split({r.x0, r.y0, pos, r.y1});
        split({pos + t, r.y0, r.x1, r.y1});
      } else {
        split({r.x0, r.y0, r.x1, pos});
        split({r.x0, pos + t, r.x1, r.y1});
      }
      return;
    }
  };
  split({t, t, map.width() - t, map.height() - t});
  return doors;
}

// Obstacles: discs and rotated rectangles inside the outer walls (`t` cells), kept away from the doors.
void add_obstacles(GridMap& map, const MapGeneratorOptions& o, int t, const std::vector<Rect>& doors, Rng& rng) {
  const double res = o.resolution();
  const int W = map.width(), H = map.height();
  const double door_gap = 2.0 * o.robot_radius() + res;
  int placed = 0;
  for (int attempt = 0; attempt < 30 * o.obstacles() && placed < o.obstacles(); ++attempt) {
    const bool round = rng.uniform() < o.round_obstacle_fraction();
    const double sx = rng.uniform(o.obstacle_min_size(), o.obstacle_max_size());
    const double sy = rng.uniform(o.obstacle_min_size(), o.obstacle_max_size());
    const double angle = rng.uniform(0.0, kPi);
    const double bound = round ? 0.5 * sx : 0.5 * std::hypot(sx, sy);
    const double lo = t * res + bound;
    const Eigen::Vector2d c(rng.uniform(lo, W * res - lo), rng.uniform(lo, H * res - lo));
    if (W * res - lo <= lo || H * res - lo <= lo) continue;
    bool near_door = false;
    for (const Rect& d : doors) {
      const double dx = std::max({d.x0 * res - c.x(), 0.0, c.x() - d.x1 * res});
      const double dy = std::max({d.y0 * res - c.y(), 0.0, c.y() - d.y1 * res});
      near_door = near_door || std::hypot(dx, dy) < bound + door_gap;
    }
    if (near_door) continue;
    const double cs = std::cos(angle), sn = std::sin(angle);
    const Cell a = map.world_to_cell(c - Eigen::Vector2d(bound, bound));
    const Cell b = map.world_to_cell(c + Eigen::Vector2d(bound, bound));
    for (int y = std::max(a.y, 0); y <= std::min(b.y, H - 1); ++y)
      for (int x = std::max(a.x, 0); x <= std::min(b.x, W - 1); ++x) {
        const Eigen::Vector2d p = map.cell_to_world({x, y}) - c;
        const bool inside =
            round ? p.norm() <= 0.5 * sx
                  : std::abs(cs * p.x() + sn * p.y()) <= 0.5 * sx && std::abs(-sn * p.x() + cs * p.y()) <= 0.5 * sy;
        if (inside) map.set(x, y, CellState::kOccupied);
      }
    ++placed;
  }
}

// Connected free space: keep the largest traversable component K, the free cells within
// robot_radius + one cell of it, and of those the 8-connected free component containing K.
void keep_connected_free_space(GridMap& map, const MapGeneratorOptions& o) {
  const double res = o.resolution();
  const int W = map.width(), H = map.height();
  const NavGrid nav = make_nav_grid(map, o.robot_radius());
  const Components comps = connected_components(nav.traversable, W, H);
  const int main = comps.largest();
  if (main == 0) {
    std::ostringstream msg;
    msg << "procedural map: key 'map.generator': no space a robot of radius " << o.robot_radius() << " m can drive in ("
        << o.width() << " x " << o.height() << " m); use a larger map or fewer obstacles";
    throw Error(msg.str());
  }
  cv::Mat not_main(H, W, CV_8U, cv::Scalar(255));
  int seed_cell = -1;
  for (int i = 0; i < W * H; ++i)
    if (comps.labels[i] == main) {
      not_main.data[i] = 0;
      if (seed_cell < 0) seed_cell = i;
    }
  cv::Mat dist;
  cv::distanceTransform(not_main, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  const float reach = static_cast<float>((o.robot_radius() + res) / res);
  std::vector<uint8_t> keep(static_cast<size_t>(W) * H, 0);
  for (int i = 0; i < W * H; ++i)
    keep[i] = map.cells()[i] == static_cast<uint8_t>(CellState::kFree) &&
              reinterpret_cast<const float*>(dist.data)[i] <= reach;
  const Components free_comps = connected_components(keep, W, H);
  const int keep_label = free_comps.labels[seed_cell];
  for (int i = 0; i < W * H; ++i)
    if (free_comps.labels[i] != keep_label) map.cells()[i] = static_cast<uint8_t>(CellState::kOccupied);
}

}  // namespace

GridMap generate_map(const MapGeneratorOptions& o, uint64_t seed) {
  validate(o);
  const double res = o.resolution();
  const int W = static_cast<int>(std::lround(o.width() / res));
  const int H = static_cast<int>(std::lround(o.height() / res));
  const int t = std::max(1, static_cast<int>(std::lround(o.wall_thickness() / res)));
  const int min_room = static_cast<int>(std::lround(o.min_room_size() / res));
  const int door = std::max(1, static_cast<int>(std::lround(o.door_width() / res)));
  const int margin = static_cast<int>(std::ceil(o.robot_radius() / res)) + 1;
  Rng rng(seed);

  GridMap map(W, H, res, Eigen::Vector2d::Zero(), CellState::kFree);
  fill(map, {0, 0, W, t}, CellState::kOccupied);  // the outer walls
  fill(map, {0, H - t, W, H}, CellState::kOccupied);
  fill(map, {0, 0, t, H}, CellState::kOccupied);
  fill(map, {W - t, 0, W, H}, CellState::kOccupied);
  // One stream, in this order: the rooms' draws, then the obstacles'.
  const std::vector<Rect> doors = add_rooms(map, t, min_room, door, margin, rng);
  add_obstacles(map, o, t, doors, rng);
  keep_connected_free_space(map, o);
  std::ostringstream src;
  src << "procedural map (seed " << seed << ")";
  map.set_source(src.str());
  return map;
}

}  // namespace m2as::envs
