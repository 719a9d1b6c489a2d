// Shortest open paths through places (tour.h; docs/design.md#baselines, `tour`).
#include "m2as/envs/world/tour.h"

#include <algorithm>
#include <limits>

#include <fmt/format.h>

#include "m2as/core/error.h"

namespace m2as::envs {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

double route_length(const LegLengths& legs, int before, int start, const std::vector<int>& order) {
  double length = 0;
  for (int p : order) length += legs(before, start, p), before = start, start = p;
  return length;
}

// Held–Karp with the place before in the state: best[(set · n + j) · (n + 1) + i] is the shortest path from the start
// through the places of `set` that ends at place j, reached from place i (i = n: from the start).
Route held_karp(const LegLengths& legs, int before, int start, const std::vector<int>& through) {
  const int n = static_cast<int>(through.size());
  const size_t sets = size_t{1} << n, width = static_cast<size_t>(n) + 1;
  const auto at = [&](size_t set, int j, int i) { return (set * n + j) * width + i; };
  std::vector<double> best(sets * n * width, kInf);
  std::vector<int> earlier(best.size(), -1);  // the place before i on that path (n: the start)
  const auto place = [&](int i) { return i == n ? start : through[i]; };
  for (int j = 0; j < n; ++j) best[at(size_t{1} << j, j, n)] = legs(before, start, through[j]);
  for (size_t set = 1; set < sets; ++set)
    for (int j = 0; j < n; ++j) {
      if (!(set >> j & 1)) continue;
      for (int i = 0; i <= n; ++i) {
        const double here = best[at(set, j, i)];
        if (here == kInf) continue;
        for (int k = 0; k < n; ++k) {
          if (set >> k & 1) continue;
          const size_t next = at(set | size_t{1} << k, k, j);
          const double length = here + legs(place(i), through[j], through[k]);
          if (length < best[next]) best[next] = length, earlier[next] = i;
        }
      }
    }
  const size_t all = sets - 1;
  int end = 0, from = n;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i <= n; ++i)
      if (best[at(all, j, i)] < best[at(all, end, from)]) end = j, from = i;
  Route route{best[at(all, end, from)], {}};
  if (route.length == kInf) return route;
  for (size_t set = all; end != n;) {
    route.order.push_back(through[end]);
    const int i = from;
    from = i == n ? n : earlier[at(set, end, i)];
    set &= ~(size_t{1} << end);
    end = i;
  }
  std::reverse(route.order.begin(), route.order.end());
  return route;
}

// Nearest neighbour from the start, then 2-opt: reverse any stretch of the order that shortens the whole path
// (lengths recomputed whole, since legs need not be symmetric), until none does.
Route nearest_then_two_opt(const LegLengths& legs, int before, int start, std::vector<int> left) {
  Route route;
  for (int prev = before, at = start; !left.empty();) {
    auto next =
        std::min_element(left.begin(), left.end(), [&](int a, int b) { return legs(prev, at, a) < legs(prev, at, b); });
    prev = at, at = *next;
    route.order.push_back(at);
    left.erase(next);
  }
  route.length = route_length(legs, before, start, route.order);
  for (bool better = true; better;) {
    better = false;
    for (size_t i = 0; i + 1 < route.order.size(); ++i)
      for (size_t j = i + 1; j < route.order.size(); ++j) {
        std::reverse(route.order.begin() + i, route.order.begin() + j + 1);
        const double length = route_length(legs, before, start, route.order);
        if (length < route.length - 1e-12) {
          route.length = length, better = true;
        } else {
          std::reverse(route.order.begin() + i, route.order.begin() + j + 1);
        }
      }
  }
  return route;
}

void check_places(const LegLengths& legs, int before, int start, const std::vector<int>& through) {
  const auto outside = [&](int p) { return p < 0 || p >= legs.places(); };
  if (outside(before) || outside(start) || std::any_of(through.begin(), through.end(), outside))
    throw Error(fmt::format("tour: a place outside the {} of the leg lengths", legs.places()));
  if (std::find(through.begin(), through.end(), start) != through.end())
    throw Error(fmt::format("tour: the start {} is also a place to visit", start));
}

}  // namespace

LegLengths::LegLengths(int places) : places_(places), length_(static_cast<size_t>(places) * places * places, kInf) {}

LegLengths::LegLengths(const Eigen::MatrixXd& distance) : LegLengths(static_cast<int>(distance.rows())) {
  if (distance.cols() != distance.rows())
    throw Error(fmt::format("tour: the distance matrix is {} × {}, not square", distance.rows(), distance.cols()));
  for (int before = 0; before < places_; ++before)
    for (int from = 0; from < places_; ++from)
      for (int to = 0; to < places_; ++to) (*this)(before, from, to) = distance(from, to);
}

Route exact_path_through(const LegLengths& legs, int before, int start, const std::vector<int>& through) {
  check_places(legs, before, start, through);
  if (through.size() > 16) throw Error(fmt::format("tour: {} places are too many for Held–Karp", through.size()));
  return through.empty() ? Route{} : held_karp(legs, before, start, through);
}

Route heuristic_path_through(const LegLengths& legs, int before, int start, const std::vector<int>& through) {
  check_places(legs, before, start, through);
  return nearest_then_two_opt(legs, before, start, through);
}

Route shortest_path_through(const LegLengths& legs, int before, int start, const std::vector<int>& through) {
  return static_cast<int>(through.size()) <= kExactTourPlaces ? exact_path_through(legs, before, start, through)
                                                              : heuristic_path_through(legs, before, start, through);
}

Route shortest_path_through(const Eigen::MatrixXd& distance, int start, const std::vector<int>& through) {
  return shortest_path_through(LegLengths(distance), start, start, through);
}

}  // namespace m2as::envs
