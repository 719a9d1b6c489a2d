// Mean, sd and Student-t confidence intervals, and paired bootstrap intervals (docs/design.md#metrics).
#include "m2as/trainers/evaluation/statistics.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>

#include "m2as/core/error.h"
#include "m2as/core/random.h"

namespace m2as::trainers {

nlohmann::json stat_json(const Stat& s) {
  return nlohmann::json{
      {"mean", s.mean},
      {"sd", s.sd},
      {"ci95", std::isfinite(s.ci95) ? nlohmann::json{s.mean - s.ci95, s.mean + s.ci95} : nlohmann::json(nullptr)}};
}

double student_t975(int64_t dof) {
  static const double kTable[] = {12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
                                  2.201,  2.179, 2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086,
                                  2.080,  2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042};
  if (dof < 1) return std::nan("");
  if (dof <= 30) return kTable[dof - 1];
  // Cornish-Fisher expansion of t around the normal quantile z (Abramowitz & Stegun 26.7.5).
  const double z = 1.959963984540054, n = static_cast<double>(dof);
  const double z3 = z * z * z, z5 = z3 * z * z, z7 = z5 * z * z;
  return z + (z3 + z) / (4 * n) + (5 * z5 + 16 * z3 + 3 * z) / (96 * n * n) +
         (3 * z7 + 19 * z5 + 17 * z3 - 15 * z) / (384 * n * n * n);
}

Stat stat_of(const std::vector<double>& v) {
  Stat s;
  if (v.empty()) return s;
  s.mean = std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
  double ss = 0;
  for (double x : v) ss += (x - s.mean) * (x - s.mean);
  s.sd = v.size() > 1 ? std::sqrt(ss / static_cast<double>(v.size() - 1)) : 0.0;
  const auto n = static_cast<int64_t>(v.size());
  s.ci95 = n > 1 ? student_t975(n - 1) * s.sd / std::sqrt(static_cast<double>(n)) : std::nan("");
  return s;
}

namespace {

// Uniform indices in [0, n) from a splitmix64 sequence (Lemire's multiply-shift; its bias, below n / 2^64, is far
// below the bootstrap's own error): the same on every platform, unlike std::uniform_int_distribution.
class Indices {
 public:
  explicit Indices(uint64_t seed) : state_(seed) {}
  size_t operator()(size_t n) {
    state_ = splitmix64(state_);
    return static_cast<size_t>((static_cast<unsigned __int128>(state_) * n) >> 64);
  }

 private:
  uint64_t state_;
};

// The q-quantile of sorted values, linear between order statistics (Hyndman & Fan's type 7).
double quantile(const std::vector<double>& sorted, double q) {
  const double h = q * static_cast<double>(sorted.size() - 1);
  const auto lo = static_cast<size_t>(std::floor(h));
  const size_t hi = std::min(lo + 1, sorted.size() - 1);
  return sorted[lo] + (h - static_cast<double>(lo)) * (sorted[hi] - sorted[lo]);
}

}  // namespace

PairedDifference paired_bootstrap(const std::vector<double>& a, const std::vector<double>& b, int resamples,
                                  uint64_t seed, const std::vector<int64_t>& cluster) {
  if (a.size() != b.size() || a.empty())
    throw Error(fmt::format("paired bootstrap: need pairs, got {} and {} values", a.size(), b.size()));
  if (!cluster.empty() && cluster.size() != a.size())
    throw Error(fmt::format("paired bootstrap: {} cluster ids for {} pairs", cluster.size(), a.size()));
  if (resamples < 1) throw Error(fmt::format("paired bootstrap: {} resamples", resamples));
  std::vector<double> d(a.size());
  for (size_t i = 0; i < a.size(); ++i) d[i] = a[i] - b[i];
  PairedDifference out;
  out.pairs = static_cast<int64_t>(d.size());
  out.mean = std::accumulate(d.begin(), d.end(), 0.0) / static_cast<double>(d.size());
  // The pairs of each cluster (one cluster of all pairs without ids).
  std::vector<std::vector<double>> groups;
  if (cluster.empty()) {
    groups.push_back(d);
  } else {
    std::map<int64_t, size_t> index;
    for (size_t i = 0; i < d.size(); ++i) {
      const auto [it, fresh] = index.emplace(cluster[i], groups.size());
      if (fresh) groups.emplace_back();
      groups[it->second].push_back(d[i]);
    }
  }
  Indices draw(derive_seed(seed, 0x626f6f74));  // "boot"
  std::vector<double> means(static_cast<size_t>(resamples));
  for (auto& m : means) {
    double sum = 0;
    size_t count = 0;
    for (size_t c = 0; c < groups.size(); ++c) {
      const auto& g = groups.size() == 1 ? groups[0] : groups[draw(groups.size())];
      for (size_t j = 0; j < g.size(); ++j) sum += g[draw(g.size())];
      count += g.size();
    }
    m = sum / static_cast<double>(count);
  }
  std::sort(means.begin(), means.end());
  out.low = quantile(means, 0.025);
  out.high = quantile(means, 0.975);
  return out;
}

}  // namespace m2as::trainers

namespace m2as::trainers {

double front_area(std::vector<FrontPoint> points, double low, double high) {
  if (!(high > low) || !std::isfinite(low) || !std::isfinite(high))
    throw Error(fmt::format("front: the path range [{}, {}] is empty", low, high));
  for (const auto& p : points)
    if (!std::isfinite(p.path) || !std::isfinite(p.accuracy))
      throw Error(fmt::format("front: a point ({}, {}) is not finite", p.path, p.accuracy));
  std::sort(points.begin(), points.end(), [](const FrontPoint& a, const FrontPoint& b) {
    return a.path < b.path || (a.path == b.path && a.accuracy > b.accuracy);
  });
  if (points.empty() || points.front().path > low)
    throw Error(fmt::format("front: no team drives {} m or less (add the stop baseline's point)", low));
  // The upper hull by the monotone chain, up to its most accurate point: what mixtures attain, non-decreasing.
  std::vector<FrontPoint> hull;
  for (const auto& p : points) {
    if (!hull.empty() && p.accuracy <= hull.back().accuracy) continue;  // as far or farther, not more accurate
    while (hull.size() >= 2) {
      const auto& a = hull[hull.size() - 2];
      const auto& b = hull.back();
      // b lies on or below the chord a–p: drop it.
      if ((b.accuracy - a.accuracy) * (p.path - a.path) <= (p.accuracy - a.accuracy) * (b.path - a.path))
        hull.pop_back();
      else
        break;
    }
    hull.push_back(p);
  }
  // F(p) on [low, high], piecewise linear through the hull and flat after it; integrated exactly.
  const auto value = [&](double x) {
    if (x >= hull.back().path) return hull.back().accuracy;
    size_t i = 1;
    while (hull[i].path < x) ++i;
    const auto &a = hull[i - 1], &b = hull[i];
    return a.accuracy + (b.accuracy - a.accuracy) * (x - a.path) / (b.path - a.path);
  };
  std::vector<double> knots{low, high};
  for (const auto& p : hull)
    if (p.path > low && p.path < high) knots.push_back(p.path);
  std::sort(knots.begin(), knots.end());
  double area = 0;
  for (size_t k = 1; k < knots.size(); ++k)
    area += (knots[k] - knots[k - 1]) * (value(knots[k - 1]) + value(knots[k])) / 2;
  return area / (high - low);
}

}  // namespace m2as::trainers
