// Statistics of evaluations over episodes and seeds (docs/design.md#metrics): the mean, sd and
// the 95 % confidence interval of the mean by Student's t.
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

}  // namespace m2as::trainers
