// Mean, sd and Student-t confidence intervals (docs/design.md#metrics).
#include "m2as/trainers/evaluation/statistics.h"

#include <cmath>
#include <numeric>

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

}  // namespace m2as::trainers
