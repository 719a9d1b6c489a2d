// The pictures of a training run (docs/design.md#run-folders): return.png and loss.png drawn from
// all of metrics.csv (a resumed run's rounds too), evaluation.png from this process's
// evaluations.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "m2as/trainers/evaluation/policy_evaluation.h"
#include "m2as/trainers/plot/plot.h"
#include "m2as/trainers/rl/rl_config.h"

namespace m2as::trainers {

/// A centred moving average over `window` points (fewer at the ends) and the sd of the points in
/// each window: the smoothed training curve of return.png and its band.
Series smoothed(const std::string& name, const std::vector<double>& x, const std::vector<double>& y, size_t window);

/// return.png (the training return per round, smoothed with its band, the greedy evaluations with
/// their 95 % CI and the `baselines`' evaluation returns on the same seeds as reference lines)
/// and loss.png (every DQN loss term), from the metrics file `metrics` into `out_dir`.
void plot_training_curves(const std::string& out_dir, const std::string& metrics,
                          const std::vector<std::pair<std::string, double>>& baselines, const RLConfig& config);

/// evaluation.png: the greedy evaluations of a run against the transitions stored, each a mean ±
/// sd over its episodes.
class EvaluationCurves {
 public:
  /// One evaluation, after `transitions` transitions.
  void add(const PolicyEvaluation& evaluation, double transitions);
  /// Accuracy, most-informative share, path and return, one panel each, into `path`.
  void plot(const std::string& path, int64_t episodes) const;

 private:
  Series return_{"greedy", {}, {}}, accuracy_{"greedy", {}, {}}, mia_{"greedy", {}, {}}, path_{"greedy", {}, {}};
};

}  // namespace m2as::trainers
