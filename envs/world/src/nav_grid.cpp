// Traversable space, components and standoff rings (docs/design.md#distances).
#include "m2as/envs/world/nav_grid.h"

#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "m2as/core/error.h"

namespace m2as::envs {

Cell NavGrid::world_to_cell(const Eigen::Vector2d& p) const {
  return {static_cast<int>(std::floor((p.x() - origin.x()) / resolution)),
          static_cast<int>(std::floor((p.y() - origin.y()) / resolution))};
}

Eigen::Vector2d NavGrid::cell_to_world(const Cell& c) const {
  return {origin.x() + (c.x + 0.5) * resolution, origin.y() + (c.y + 0.5) * resolution};
}

int NavGrid::count_traversable() const {
  int n = 0;
  for (uint8_t v : traversable) n += v != 0;
  return n;
}

NavGrid make_nav_grid(const GridMap& map, double robot_radius) {
  if (!(robot_radius >= 0.0) || !std::isfinite(robot_radius)) {
    std::ostringstream msg;
    msg << map.source() << ": robot radius: expected a number >= 0, got " << robot_radius;
    throw Error(msg.str());
  }
  NavGrid nav;
  nav.width = map.width();
  nav.height = map.height();
  nav.resolution = map.resolution();
  nav.origin = map.origin();
  nav.robot_radius = robot_radius;
  const int w = nav.width, h = nav.height;
  // Free mask padded by one non-free cell all round, so that outside the map is an obstacle.
  cv::Mat free_mask(h + 2, w + 2, CV_8U, cv::Scalar(0));
  const auto& cells = map.cells();
  for (int y = 0; y < h; ++y) {
    uint8_t* row = free_mask.ptr<uint8_t>(y + 1) + 1;
    for (int x = 0; x < w; ++x) row[x] = cells[y * w + x] == static_cast<uint8_t>(CellState::kFree) ? 255 : 0;
  }
  cv::Mat dist;
  cv::distanceTransform(free_mask, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  nav.clearance.assign(static_cast<size_t>(w) * h, 0.0f);
  nav.traversable.assign(static_cast<size_t>(w) * h, 0);
  const float res = static_cast<float>(map.resolution());
  for (int y = 0; y < h; ++y) {
    const float* row = dist.ptr<float>(y + 1) + 1;
    for (int x = 0; x < w; ++x) {
      const float d = row[x];
      const float c = d > 0.0f ? (d - 0.5f) * res : 0.0f;
      nav.clearance[y * w + x] = c;
      nav.traversable[y * w + x] = d > 0.0f && c > robot_radius ? 1 : 0;
    }
  }
  return nav;
}

void block_object(NavGrid& nav, const Object& object, Shape shape) {
  const double reach = nav.robot_radius + 0.5 * nav.resolution;
  const double extent = bounding_radius(object, shape) + reach;
  const Cell lo = nav.world_to_cell(object.position - Eigen::Vector2d(extent, extent));
  const Cell hi = nav.world_to_cell(object.position + Eigen::Vector2d(extent, extent));
  for (int y = std::max(lo.y, 0); y <= std::min(hi.y, nav.height - 1); ++y)
    for (int x = std::max(lo.x, 0); x <= std::min(hi.x, nav.width - 1); ++x)
      if (signed_distance(object, shape, nav.cell_to_world({x, y})) < reach) nav.traversable[y * nav.width + x] = 0;
}

int Components::largest() const {
  int best = 0;
  for (int l = 1; l < static_cast<int>(sizes.size()); ++l)
    if (sizes[l] > sizes[best]) best = l;
  return best;
}

Components connected_components(const std::vector<uint8_t>& mask, int width, int height) {
  Components out;
  cv::Mat m(height, width, CV_8U, const_cast<uint8_t*>(mask.data()));
  cv::Mat labels;
  const int n = cv::connectedComponents(m, labels, 8, CV_32S);  // n includes the background 0
  out.labels.assign(static_cast<size_t>(width) * height, 0);
  out.sizes.assign(std::max(n, 1), 0);
  for (int y = 0; y < height; ++y) {
    const int* row = labels.ptr<int>(y);
    for (int x = 0; x < width; ++x) {
      out.labels[y * width + x] = row[x];
      if (row[x] > 0) ++out.sizes[row[x]];
    }
  }
  return out;
}

std::vector<int> standoff_ring(const NavGrid& nav, const Eigen::Vector2d& centre, double standoff) {
  std::vector<int> ring;
  const double tol = nav.resolution * std::sqrt(0.5);
  const double extent = standoff + tol + nav.resolution;
  const Cell lo = nav.world_to_cell(centre - Eigen::Vector2d(extent, extent));
  const Cell hi = nav.world_to_cell(centre + Eigen::Vector2d(extent, extent));
  for (int y = std::max(lo.y, 0); y <= std::min(hi.y, nav.height - 1); ++y)
    for (int x = std::max(lo.x, 0); x <= std::min(hi.x, nav.width - 1); ++x) {
      const int i = y * nav.width + x;
      if (!nav.traversable[i]) continue;
      const double r = (nav.cell_to_world({x, y}) - centre).norm();
      if (std::abs(r - standoff) <= tol) ring.push_back(i);
    }
  return ring;
}

}  // namespace m2as::envs
