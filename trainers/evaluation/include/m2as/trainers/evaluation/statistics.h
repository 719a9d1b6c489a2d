// Statistics of evaluations over episodes and seeds (docs/design.md#metrics): the mean, sd and
// the 95 % confidence interval of the mean by Student's t, and the paired bootstrap interval of
// the difference between two policies that played the same episodes.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <vector>

namespace m2as::trainers {

/// Mean, standard deviation (n − 1) and the half width of the 95 % confidence interval of the
/// mean (Student's t with n − 1 degrees of freedom: t · sd / √n; NaN for n < 2) over episodes.
struct Stat {
  double mean = 0, sd = 0, ci95 = 0;
};
/// The Stat of `values` (all zero for none).
Stat stat_of(const std::vector<double>& values);
/// {"mean", "sd", "ci95": [low, high]} (ci95 null for fewer than two episodes): how JSON files
/// give a Stat.
nlohmann::json stat_json(const Stat& s);
/// The 0.975 quantile of Student's t with `dof` degrees of freedom (exact to 3 decimals for
/// dof <= 30, a Cornish-Fisher expansion above; 1.96 in the limit).
double student_t975(int64_t dof);

/// The mean of a − b over pairs (two policies on the same episodes) and its 95 % interval.
struct PairedDifference {
  double mean = 0, low = 0, high = 0;
  int64_t pairs = 0;
  /// The interval excludes 0: the sign of the difference is shown.
  bool shown() const { return low > 0 || high < 0; }
};

/// The percentile bootstrap of the mean paired difference (Efron & Tibshirani 1993, ch. 13):
/// `resamples` times the pairs are drawn with replacement and the mean of their differences
/// taken; the interval is the 2.5 % and 97.5 % quantiles of those means. With `cluster` (one id
/// per pair, e.g. the seed of the run that played it) the draw has two stages: clusters with
/// replacement, then pairs with replacement within each drawn cluster, so the interval also
/// holds the spread between runs (docs/design.md#metrics). The same arguments give the same
/// interval. m2as::Error for no pairs, or sizes that differ.
PairedDifference paired_bootstrap(const std::vector<double>& a, const std::vector<double>& b, int resamples = 10000,
                                  uint64_t seed = 0, const std::vector<int64_t>& cluster = {});

/// A team's figures on the accuracy-path plane: its mean path (m) and PoI accuracy over episodes.
struct FrontPoint {
  double path = 0, accuracy = 0;
};

/// The primary endpoint of a front (docs/design.md#fronts): the mean over path budgets p in [low, high] of the best
/// accuracy attainable with a mean path of at most p by playing the teams of `points` with some probabilities, the
/// upper concave envelope of the points kept flat after its most accurate one. `points` must hold one at a path of
/// at most `low` (the `stop` baseline at 0 m), so that every budget has a team. m2as::Error otherwise, for
/// non-finite figures, or for high <= low.
double front_area(std::vector<FrontPoint> points, double low, double high);

}  // namespace m2as::trainers
