// Tests of envs/world/src/distance_field.cpp, the shortest-path distance fields of docs/design.md#world on small
// hand-made maps: hand-computed distances, √2 diagonals, no corner cutting, inflation closing a
// one-cell gap, unreachable goals, several sources; equal bit for bit to a binary-heap Dijkstra on random maps.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <queue>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "m2as/envs/world/distance_field.h"

using namespace m2as::envs;

namespace {

const double kS2 = std::sqrt(2.0);

DistanceField field_from(const GridMap& map, double radius, Cell source) {
  const NavGrid nav = make_nav_grid(map, radius);
  return compute_distance_field(nav, {nav.index(source)});
}

// 5 × 5, a wall across y = 2 with a gap at x = 4 (top row first).
GridMap wall_map() { return grid_map_from_ascii({".....", ".....", "####.", ".....", "....."}); }

}  // namespace

TEST(DistanceField, StraightAndDiagonalStepsCostOneAndRootTwo) {
  const DistanceField f = field_from(wall_map(), 0.0, {0, 0});
  EXPECT_FLOAT_EQ(f.at({0, 0}), 0.0f);
  EXPECT_FLOAT_EQ(f.at({4, 0}), 4.0f);
  EXPECT_NEAR(f.at({1, 1}), kS2, 1e-6);
  EXPECT_NEAR(f.at({3, 1}), 2.0 + kS2, 1e-6);  // octile distance
  EXPECT_NEAR(f.at({4, 1}), 3.0 + kS2, 1e-6);
}

TEST(DistanceField, GoesAroundTheWallThroughTheGapWithoutCuttingCorners) {
  const DistanceField f = field_from(wall_map(), 0.0, {0, 0});
  // Into the gap (4, 2) only from (4, 1): a diagonal from (3, 1) would cut the wall's corner.
  EXPECT_NEAR(f.at({4, 2}), 4.0 + kS2, 1e-6);
  EXPECT_NEAR(f.at({4, 3}), 5.0 + kS2, 1e-6);
  // (4, 3) -> (3, 4) diagonal, then 3 steps left.
  EXPECT_NEAR(f.at({0, 4}), 8.0 + 2.0 * kS2, 1e-5);
  EXPECT_NEAR(f.at({3, 3}), 6.0 + kS2, 1e-6);            // (4,3) -> (3,3); the diagonal from (4,2) is a corner cut
  EXPECT_EQ(f.at({0, 2}), DistanceField::kUnreachable);  // a wall cell
}

TEST(DistanceField, DescendingGivesAShortestPathToTheSource) {
  const DistanceField f = field_from(wall_map(), 0.0, {0, 0});
  const auto path = f.descend({0, 4});
  ASSERT_FALSE(path.empty());
  EXPECT_EQ(path.front(), (Cell{0, 4}));
  EXPECT_EQ(path.back(), (Cell{0, 0}));
  double length = 0.0;
  bool through_gap = false;
  for (size_t i = 1; i < path.size(); ++i) {
    const int dx = std::abs(path[i].x - path[i - 1].x), dy = std::abs(path[i].y - path[i - 1].y);
    ASSERT_LE(dx, 1);
    ASSERT_LE(dy, 1);
    length += dx + dy == 2 ? kS2 : 1.0;
    through_gap = through_gap || path[i] == Cell{4, 2};
  }
  EXPECT_NEAR(length, f.at({0, 4}), 1e-5);
  EXPECT_TRUE(through_gap);
}

TEST(DistanceField, NoDiagonalSqueezeBetweenTwoWallCorners) {
  const GridMap map = grid_map_from_ascii({".#", "#."});
  const DistanceField f = field_from(map, 0.0, {0, 1});
  EXPECT_EQ(f.at({1, 0}), DistanceField::kUnreachable);
  EXPECT_TRUE(f.descend({1, 0}).empty());
}

TEST(DistanceField, InflationByTheRobotRadiusClosesAOneCellGap) {
  // 9 × 7 with a wall across y = 3 and a one-cell gap at x = 4.
  const GridMap map =
      grid_map_from_ascii({".........", ".........", ".........", "####.####", ".........", ".........", "........."});
  const DistanceField thin = field_from(map, 0.4, {4, 1});  // radius below half a cell: fits
  EXPECT_NEAR(thin.at({4, 5}), 4.0, 1e-6);
  const NavGrid wide_nav = make_nav_grid(map, 0.6);
  EXPECT_FALSE(wide_nav.is_traversable({4, 3}));
  EXPECT_TRUE(wide_nav.is_traversable({4, 1}));
  const DistanceField wide = compute_distance_field(wide_nav, {wide_nav.index({4, 1})});
  EXPECT_EQ(wide.at({4, 5}), DistanceField::kUnreachable);
  EXPECT_FALSE(wide.reachable({4, 5}));
  EXPECT_TRUE(wide.descend({4, 5}).empty());
}

TEST(DistanceField, UnreachableGoalInAClosedRoomIsInfiniteNotZero) {
  const GridMap map = grid_map_from_ascii({".......", ".###...", ".#.#...", ".###...", "......."});
  const DistanceField f = field_from(map, 0.0, {6, 0});
  EXPECT_EQ(f.at({2, 2}), DistanceField::kUnreachable);
  EXPECT_GT(f.at({0, 4}), 0.0f);
  EXPECT_LT(f.at({0, 4}), DistanceField::kUnreachable);
}

TEST(DistanceField, SeveralSourcesGiveTheDistanceToTheNearest) {
  const GridMap map(7, 1, 1.0);
  const NavGrid nav = make_nav_grid(map, 0.0);
  const DistanceField f = compute_distance_field(nav, {nav.index({0, 0}), nav.index({6, 0})});
  EXPECT_FLOAT_EQ(f.at({3, 0}), 3.0f);
  EXPECT_FLOAT_EQ(f.at({5, 0}), 1.0f);
  // No traversable source at all: unreachable everywhere.
  const DistanceField none = compute_distance_field(nav, {});
  EXPECT_EQ(none.at({3, 0}), DistanceField::kUnreachable);
}

namespace {

// The textbook Dijkstra with a binary heap, the reference the bucket queue must equal.
std::vector<float> heap_dijkstra(const NavGrid& nav, const std::vector<int>& sources) {
  const int w = nav.width, h = nav.height;
  std::vector<float> cost(static_cast<size_t>(w) * h, DistanceField::kUnreachable);
  using Item = std::pair<float, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> heap;
  for (int s : sources)
    if (nav.traversable[s] && cost[s] != 0.0f) cost[s] = 0.0f, heap.push({0.0f, s});
  const int dx[8] = {1, -1, 0, 0, 1, 1, -1, -1}, dy[8] = {0, 0, 1, -1, 1, -1, 1, -1};
  while (!heap.empty()) {
    const auto [d, i] = heap.top();
    heap.pop();
    if (d > cost[i]) continue;
    const int x = i % w, y = i / w;
    for (int k = 0; k < 8; ++k) {
      const Cell n{x + dx[k], y + dy[k]};
      if (!nav.is_traversable(n)) continue;
      if (k >= 4 && (!nav.is_traversable({n.x, y}) || !nav.is_traversable({x, n.y}))) continue;
      const float nd = d + (k >= 4 ? 1.41421356237309515f : 1.0f);
      if (nd < cost[nav.index(n)]) cost[nav.index(n)] = nd, heap.push({nd, nav.index(n)});
    }
  }
  return cost;
}

}  // namespace

// On random cluttered maps (a quarter of the cells walls) with one to five sources, the fields are
// those of a binary-heap Dijkstra bit for bit, one at a time and several at once.
TEST(DistanceField, EqualsABinaryHeapDijkstraBitForBit) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    const int w = 5 + static_cast<int>(rng() % 60), h = 5 + static_cast<int>(rng() % 60);
    std::vector<std::string> rows(h, std::string(w, '.'));
    for (auto& r : rows)
      for (auto& c : r) c = rng() % 4 == 0 ? '#' : '.';
    const NavGrid nav = make_nav_grid(grid_map_from_ascii(rows), 0.0);
    std::vector<std::vector<int>> sources(3);
    for (auto& s : sources)
      for (int k = 0, n = 1 + static_cast<int>(rng() % 5); k < n; ++k) s.push_back(static_cast<int>(rng() % (w * h)));
    const auto fields = compute_distance_fields(nav, sources);
    ASSERT_EQ(fields.size(), sources.size());
    for (size_t n = 0; n < sources.size(); ++n) {
      const auto expected = heap_dijkstra(nav, sources[n]);
      EXPECT_EQ(fields[n].values(), expected) << "trial " << trial << " field " << n;
      EXPECT_EQ(compute_distance_field(nav, sources[n]).values(), expected) << "trial " << trial;
    }
  }
}
