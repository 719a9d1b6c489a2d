// Shortest routes through a set of places, for the `tour` baseline of docs/design.md#baselines: the length of the
// shortest path that starts at one place and visits every other one (an open travelling-salesman path), where a
// leg's length may depend on the place before it (a robot stops on the side of an object it comes from).
#pragma once

#include <Eigen/Core>

#include <vector>

namespace m2as::envs {

/// Up to this many places to visit, shortest_path_through is exact (Held–Karp over (set, last, the one before),
/// O(2^n n³) time: 0.4 million steps at 9, 7.7 million at 12, and `tour` solves one per candidate, robot and world
/// at every step); beyond, it is the nearest-neighbour path improved by 2-opt until no reversal shortens it.
inline constexpr int kExactTourPlaces = 9;

/// Leg lengths of `places` places that depend on the place before: (before, from, to) is the length from `from` to
/// `to` when `from` was reached from `before`. +inf (the default): no way.
class LegLengths {
 public:
  explicit LegLengths(int places);
  /// Legs that do not depend on the place before: distance(from, to) for every `before`.
  explicit LegLengths(const Eigen::MatrixXd& distance);
  int places() const { return places_; }
  double& operator()(int before, int from, int to) { return length_[index(before, from, to)]; }
  double operator()(int before, int from, int to) const { return length_[index(before, from, to)]; }

 private:
  size_t index(int before, int from, int to) const {
    return (static_cast<size_t>(before) * places_ + from) * places_ + to;
  }
  int places_;
  std::vector<double> length_;
};

/// A path: its length and the places in visiting order (the start not included).
struct Route {
  double length = 0;
  std::vector<int> order;
};

/// A shortest path from place `start`, reached from `before`, through every place of `through` (any order, no
/// return). Exact for through.size() ≤ kExactTourPlaces (Held & Karp 1962, with the place before in the state), the
/// heuristic above beyond. Length 0 and no order when `through` is empty, +inf when every order has an infinite leg.
/// m2as::Error for a place outside the legs, or `start` in `through`.
Route shortest_path_through(const LegLengths& legs, int before, int start, const std::vector<int>& through);
/// The same for legs that do not depend on the place before (distance(from, to); need not be symmetric).
Route shortest_path_through(const Eigen::MatrixXd& distance, int start, const std::vector<int>& through);
/// The exact part alone (at any size; memory grows as 2^n · n², so n ≤ 16).
Route exact_path_through(const LegLengths& legs, int before, int start, const std::vector<int>& through);
/// The heuristic part alone (nearest neighbour, then 2-opt), at any size.
Route heuristic_path_through(const LegLengths& legs, int before, int start, const std::vector<int>& through);

}  // namespace m2as::envs
