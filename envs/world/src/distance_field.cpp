// Dijkstra distance fields on the 8-connected grid and path extraction (docs/design.md#distances).
#include "m2as/envs/world/distance_field.h"

#include <array>
#include <cmath>
#include <cstdint>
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

namespace {

// Per traversable cell, bit k set when step k (kDx/kDy) is allowed: the neighbour is inside and
// traversable, and for a diagonal both orthogonal cells it passes are too.
std::vector<uint8_t> allowed_moves(const NavGrid& nav) {
  const int w = nav.width, h = nav.height;
  const auto& trav = nav.traversable;
  std::vector<uint8_t> moves(static_cast<size_t>(w) * h, 0);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      if (!trav[y * w + x]) continue;
      uint8_t m = 0;
      for (int k = 0; k < 8; ++k) {
        const int nx = x + kDx[k], ny = y + kDy[k];
        if (nx < 0 || ny < 0 || nx >= w || ny >= h || !trav[ny * w + nx]) continue;
        if (k >= 4 && (!trav[y * w + nx] || !trav[ny * w + x])) continue;
        m |= static_cast<uint8_t>(1u << k);
      }
      moves[y * w + x] = m;
    }
  return moves;
}

// Dijkstra with a bucket queue one step wide (Dial's algorithm): every step costs at least 1, so
// cells whose tentative distance lies in [k, k+1) cannot improve one another and are final once
// the buckets below k are done; a step (<= sqrt 2) lands one or two buckets ahead, so three
// buckets in rotation suffice. Each cell's distance is the same float minimum over its settled
// neighbours as in a binary-heap Dijkstra, so the fields are equal bit for bit.
DistanceField sweep(const NavGrid& nav, const std::vector<uint8_t>& moves, const std::vector<int>& sources,
                    std::array<std::vector<int>, 3>& bucket) {
  const int w = nav.width, h = nav.height, n = w * h;
  std::vector<float> cost(static_cast<size_t>(n), DistanceField::kUnreachable);
  const int offset[8] = {1, -1, w, -w, w + 1, -w + 1, w - 1, -w - 1};
  const float step[8] = {1.0f, 1.0f, 1.0f, 1.0f, kSqrt2, kSqrt2, kSqrt2, kSqrt2};
  for (auto& b : bucket) b.clear();
  size_t pending = 0;
  for (int s : sources) {
    if (s < 0 || s >= n || !nav.traversable[s] || cost[s] == 0.0f) continue;
    cost[s] = 0.0f;
    bucket[0].push_back(s);
    ++pending;
  }
  for (size_t k = 0; pending > 0; ++k) {
    auto& here = bucket[k % 3];
    for (size_t t = 0; t < here.size(); ++t) {  // relaxations land in other buckets: `here` does not grow
      const int i = here[t];
      --pending;
      const float d = cost[i];
      // A stale entry (the cell was settled from a lower bucket) is skipped; a cell entered twice
      // into this bucket relaxes twice with its final distance, which changes nothing.
      if (static_cast<size_t>(d) != k) continue;
      for (unsigned m = moves[i]; m != 0; m &= m - 1) {
        const int dir = __builtin_ctz(m), j = i + offset[dir];
        const float nd = d + step[dir];
        if (nd < cost[j]) {
          cost[j] = nd;
          bucket[static_cast<size_t>(nd) % 3].push_back(j);
          ++pending;
        }
      }
    }
    here.clear();
  }
  return DistanceField(w, h, std::move(cost));
}

}  // namespace

DistanceField compute_distance_field(const NavGrid& nav, const std::vector<int>& sources) {
  std::array<std::vector<int>, 3> buckets;
  return sweep(nav, allowed_moves(nav), sources, buckets);
}

std::vector<DistanceField> compute_distance_fields(const NavGrid& nav, const std::vector<std::vector<int>>& sources) {
  const auto moves = allowed_moves(nav);
  std::vector<DistanceField> fields(sources.size());
  std::array<std::vector<int>, 3> buckets;  // reused: their capacity is the widest front so far
  for (size_t n = 0; n < sources.size(); ++n) fields[n] = sweep(nav, moves, sources[n], buckets);
  return fields;
}

std::vector<Cell> DistanceField::descend(const Cell& from) const {
  std::vector<Cell> path;
  if (!reachable(from)) return path;
  const int w = width_, h = height_;
  const float* cost = cost_.data();
  // The field at (x, y), unreachable outside the grid (at() without the call).
  const auto value = [&](int x, int y) { return x < 0 || y < 0 || x >= w || y >= h ? kUnreachable : cost[y * w + x]; };
  Cell cur = from;
  path.push_back(cur);
  // Every step strictly lowers the field (steps cost > 0), so this ends at a source.
  for (size_t guard = 0; guard <= cost_.size(); ++guard) {
    const float here = cost[cur.y * w + cur.x];
    if (here == 0.0f) break;
    float best = kUnreachable;
    Cell next = cur;
    for (int k = 0; k < 8; ++k) {
      const int nx = cur.x + kDx[k], ny = cur.y + kDy[k];
      const float v = value(nx, ny);
      if (!(v < here)) continue;
      float step = 1.0f;
      if (k >= 4) {
        if (!(value(nx, cur.y) < kUnreachable) || !(value(cur.x, ny) < kUnreachable)) continue;
        step = kSqrt2;
      }
      if (v + step < best) {
        best = v + step;
        next = {nx, ny};
      }
    }
    if (next == cur) break;  // cannot happen for a Dijkstra field
    cur = next;
    path.push_back(cur);
  }
  return path;
}

}  // namespace m2as::envs
