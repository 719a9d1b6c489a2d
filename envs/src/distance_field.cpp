// Dijkstra distance fields on the 8-connected grid and path extraction (docs/design.md#distances).
#include "m2as/envs/distance_field.h"

#include <cmath>
#include <queue>
#include <utility>

namespace m2as::envs {
namespace {

constexpr float kSqrt2 = 1.41421356237309515f;
constexpr int kDx[8] = {1, -1, 0, 0, 1, 1, -1, -1};
constexpr int kDy[8] = {0, 0, 1, -1, 1, -1, 1, -1};

}  // namespace

float DistanceField::at(const Cell& c) const {
  if (c.x < 0 || c.y < 0 || c.x >= width_ || c.y >= height_) return kUnreachable;
  return cost_[c.y * width_ + c.x];
}

DistanceField compute_distance_field(const NavGrid& nav, const std::vector<int>& sources) {
  const int w = nav.width, h = nav.height;
  std::vector<float> cost(static_cast<size_t>(w) * h, DistanceField::kUnreachable);
  using Item = std::pair<float, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> heap;
  for (int s : sources) {
    if (s < 0 || s >= w * h || !nav.traversable[s] || cost[s] == 0.0f) continue;
    cost[s] = 0.0f;
    heap.push({0.0f, s});
  }
  const auto& trav = nav.traversable;
  while (!heap.empty()) {
    const auto [d, i] = heap.top();
    heap.pop();
    if (d > cost[i]) continue;
    const int x = i % w, y = i / w;
    for (int k = 0; k < 8; ++k) {
      const int nx = x + kDx[k], ny = y + kDy[k];
      if (nx < 0 || ny < 0 || nx >= w || ny >= h) continue;
      const int j = ny * w + nx;
      if (!trav[j]) continue;
      float step = 1.0f;
      if (k >= 4) {  // diagonal: both orthogonal cells it passes must be traversable
        if (!trav[y * w + nx] || !trav[ny * w + x]) continue;
        step = kSqrt2;
      }
      const float nd = d + step;
      if (nd < cost[j]) {
        cost[j] = nd;
        heap.push({nd, j});
      }
    }
  }
  return DistanceField(w, h, std::move(cost));
}

std::vector<Cell> DistanceField::descend(const Cell& from) const {
  std::vector<Cell> path;
  if (!reachable(from)) return path;
  Cell cur = from;
  path.push_back(cur);
  // Every step strictly lowers the field (steps cost > 0), so this ends at a source.
  for (size_t guard = 0; guard <= cost_.size(); ++guard) {
    const float here = at(cur);
    if (here == 0.0f) break;
    float best = kUnreachable;
    Cell next = cur;
    for (int k = 0; k < 8; ++k) {
      const Cell n{cur.x + kDx[k], cur.y + kDy[k]};
      const float v = at(n);
      if (!(v < here)) continue;
      float step = 1.0f;
      if (k >= 4) {
        if (!reachable({n.x, cur.y}) || !reachable({cur.x, n.y})) continue;
        step = kSqrt2;
      }
      if (v + step < best) {
        best = v + step;
        next = n;
      }
    }
    if (next == cur) break;  // cannot happen for a Dijkstra field
    cur = next;
    path.push_back(cur);
  }
  return path;
}

}  // namespace m2as::envs
