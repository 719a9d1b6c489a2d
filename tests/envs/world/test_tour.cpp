// Tests of envs/world/src/tour.cpp, the shortest open routes of the `tour` baseline (docs/design.md#baselines):
// routes checked by hand, Held–Karp against every permutation (legs that depend on the place before, too), the
// heuristic against Held–Karp, bad input.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "m2as/core/error.h"
#include "m2as/envs/world/tour.h"

using namespace m2as;
using namespace m2as::envs;

namespace {

// Euclidean distances between points.
Eigen::MatrixXd euclidean(const std::vector<Eigen::Vector2d>& p) {
  Eigen::MatrixXd d(p.size(), p.size());
  for (size_t a = 0; a < p.size(); ++a)
    for (size_t b = 0; b < p.size(); ++b) d(a, b) = (p[a] - p[b]).norm();
  return d;
}

double length_of(const Eigen::MatrixXd& d, int start, const std::vector<int>& order) {
  double l = 0;
  for (int p : order) l += d(start, p), start = p;
  return l;
}

// The shortest route by trying every order.
double brute_force(const Eigen::MatrixXd& d, int start, std::vector<int> through) {
  std::sort(through.begin(), through.end());
  double best = std::numeric_limits<double>::infinity();
  do best = std::min(best, length_of(d, start, through));
  while (std::next_permutation(through.begin(), through.end()));
  return best;
}

std::vector<int> all_but(int start, int places) {
  std::vector<int> v;
  for (int p = 0; p < places; ++p)
    if (p != start) v.push_back(p);
  return v;
}

}  // namespace

TEST(Tour, RoutesOnALineByHand) {
  // Start at x = 0; places at −1, 2 and 3. Left first: 1 + 3 + 1 = 5; right first: 2 + 1 + 4 = 7.
  const auto d = euclidean({{0, 0}, {-1, 0}, {2, 0}, {3, 0}});
  const Route r = shortest_path_through(d, 0, {1, 2, 3});
  EXPECT_DOUBLE_EQ(r.length, 5.0);
  EXPECT_EQ(r.order, (std::vector<int>{1, 2, 3}));
  // With the far place at (−4, 0) and the others at (2, 0) and (2, 1), right first wins:
  // 2 + 1 + √37 = 9.083 against √5 + 1 + 6 = 9.236 (the other right-first order) and 4 + 6 + 1 = 11.
  const auto far = euclidean({{0, 0}, {-4, 0}, {2, 0}, {2, 1}});
  const Route f = shortest_path_through(far, 0, {1, 2, 3});
  EXPECT_DOUBLE_EQ(f.length, 3.0 + std::sqrt(37.0));
  EXPECT_EQ(f.order, (std::vector<int>{2, 3, 1}));
  // Nothing to visit: length 0; one place: its distance.
  EXPECT_EQ(shortest_path_through(d, 0, {}).length, 0.0);
  EXPECT_TRUE(shortest_path_through(d, 0, {}).order.empty());
  EXPECT_DOUBLE_EQ(shortest_path_through(d, 2, {1}).length, 3.0);
}

TEST(Tour, DirectionsCountAndNoWayIsInfinite) {
  // 0 → 1 is cheap, 1 → 0 dear; from 2 the best route is 2 → 0 → 1 (1 + 1), not 2 → 1 → 0 (1 + 9).
  Eigen::MatrixXd d(3, 3);
  d << 0, 1, 5, 9, 0, 5, 1, 1, 0;
  const Route r = shortest_path_through(d, 2, {0, 1});
  EXPECT_DOUBLE_EQ(r.length, 2.0);
  EXPECT_EQ(r.order, (std::vector<int>{0, 1}));
  // A place nothing reaches makes every route infinite; one only some legs miss is routed around.
  const double inf = std::numeric_limits<double>::infinity();
  Eigen::MatrixXd cut = d;
  cut.col(1).setConstant(inf);
  EXPECT_EQ(shortest_path_through(cut, 2, {0, 1}).length, inf);
  Eigen::MatrixXd one_way = d;
  one_way(2, 1) = inf;
  EXPECT_DOUBLE_EQ(shortest_path_through(one_way, 2, {0, 1}).length, 2.0);
}

TEST(Tour, HeldKarpEqualsEveryPermutation) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 10.0);
  for (int places = 2; places <= 8; ++places)
    for (int trial = 0; trial < 5; ++trial) {
      Eigen::MatrixXd d(places, places);  // not symmetric, no triangle inequality
      for (int a = 0; a < places; ++a)
        for (int b = 0; b < places; ++b) d(a, b) = a == b ? 0.0 : u(rng);
      const int start = trial % places;
      const auto through = all_but(start, places);
      const Route r = shortest_path_through(d, start, through);
      EXPECT_NEAR(r.length, brute_force(d, start, through), 1e-9) << places << " places, trial " << trial;
      // The order is a permutation of the places whose length is the one reported.
      auto sorted = r.order;
      std::sort(sorted.begin(), sorted.end());
      EXPECT_EQ(sorted, through);
      EXPECT_NEAR(length_of(d, start, r.order), r.length, 1e-9);
    }
}

TEST(Tour, LegsThatDependOnThePlaceBeforeEqualEveryPermutation) {
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(0.0, 10.0);
  for (int places = 3; places <= 7; ++places)
    for (int trial = 0; trial < 4; ++trial) {
      LegLengths legs(places);
      for (int p = 0; p < places; ++p)
        for (int a = 0; a < places; ++a)
          for (int b = 0; b < places; ++b) legs(p, a, b) = u(rng);
      const int before = (trial + 1) % places, start = trial % places;
      const auto through = all_but(start, places);
      const auto length = [&](const std::vector<int>& order) {
        double l = 0;
        for (int prev = before, at = start, i = 0; i < static_cast<int>(order.size()); ++i)
          l += legs(prev, at, order[i]), prev = at, at = order[i];
        return l;
      };
      auto order = through;
      double best = std::numeric_limits<double>::infinity();
      do best = std::min(best, length(order));
      while (std::next_permutation(order.begin(), order.end()));
      const Route r = shortest_path_through(legs, before, start, through);
      EXPECT_NEAR(r.length, best, 1e-9) << places << " places, trial " << trial;
      EXPECT_NEAR(length(r.order), r.length, 1e-9);
    }
}

TEST(Tour, TheHeuristicIsAValidRouteNearTheOptimumOnThePlane) {
  // 13 places, beyond the exact limit of 9: shortest_path_through takes the heuristic; on uniform points in the plane
  // nearest neighbour + 2-opt stays within 15 % of Held–Karp (measured on these seeds: 0.0 to 7.8 % above it).
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0.0, 10.0);
  for (int trial = 0; trial < 6; ++trial) {
    std::vector<Eigen::Vector2d> p(14);
    for (auto& q : p) q = {u(rng), u(rng)};
    const auto d = euclidean(p);
    const auto through = all_but(0, 14);
    const Route heuristic = shortest_path_through(d, 0, through);
    const Route exact = exact_path_through(LegLengths(d), 0, 0, through);
    auto sorted = heuristic.order;
    std::sort(sorted.begin(), sorted.end());
    EXPECT_EQ(sorted, through);
    EXPECT_NEAR(length_of(d, 0, heuristic.order), heuristic.length, 1e-9);
    EXPECT_GE(heuristic.length, exact.length - 1e-9);
    EXPECT_LE(heuristic.length, 1.15 * exact.length) << "trial " << trial << ": " << heuristic.length / exact.length;
    // Up to the limit, the exact route.
    const std::vector<int> limit(through.begin(), through.begin() + kExactTourPlaces);
    EXPECT_DOUBLE_EQ(shortest_path_through(d, 0, limit).length, exact_path_through(LegLengths(d), 0, 0, limit).length);
  }
}

TEST(Tour, BadPlacesAreRefused) {
  const auto d = euclidean({{0, 0}, {1, 0}});
  EXPECT_THROW(shortest_path_through(d, 0, {2}), Error);
  EXPECT_THROW(shortest_path_through(d, -1, {1}), Error);
  EXPECT_THROW(shortest_path_through(d, 0, {0, 1}), Error);
  EXPECT_THROW(shortest_path_through(Eigen::MatrixXd::Zero(2, 3), 0, {1}), Error);
  EXPECT_THROW(shortest_path_through(LegLengths(2), 2, 0, {1}), Error);  // the place before is outside
}
