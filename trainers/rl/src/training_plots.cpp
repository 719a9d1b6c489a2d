// return.png, loss.png and evaluation.png of `m2as train` (docs/design.md#run-folders).
#include "m2as/trainers/rl/training_plots.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "m2as/trainers/run/metrics_log.h"
#include "m2as/trainers/run/run_folder.h"

namespace m2as::trainers {

Series smoothed(const std::string& name, const std::vector<double>& x, const std::vector<double>& y, size_t window) {
  Series s{name, {}, {}, {}};
  const size_t n = std::min(x.size(), y.size()), half = window / 2;
  for (size_t i = 0; i < n; ++i) {
    const size_t lo = i >= half ? i - half : 0, hi = std::min(n, i + half + 1);
    double sum = 0, sq = 0;
    size_t count = 0;
    for (size_t j = lo; j < hi; ++j)
      if (std::isfinite(y[j])) sum += y[j], sq += y[j] * y[j], ++count;
    if (count == 0) continue;
    const double mean = sum / static_cast<double>(count);
    s.x.push_back(x[i]);
    s.y.push_back(mean);
    s.sd.push_back(count > 1 ? std::sqrt(std::max(0.0, (sq - count * mean * mean) / static_cast<double>(count - 1)))
                             : 0.0);
  }
  return s;
}

void plot_training_curves(const std::string& out_dir, const std::string& metrics_path,
                          const std::vector<std::pair<std::string, double>>& baselines, const RLConfig& cfg) {
  const auto m = read_csv_columns(metrics_path);
  const auto col = [&](const char* name) { return m.count(name) ? m.at(name) : std::vector<double>{}; };
  const auto episodes = col("episodes");
  if (episodes.empty()) return;
  const size_t window = std::max<size_t>(5, episodes.size() / 20) | 1;
  Series raw{"training return (exploring), per round", episodes, col("train_return")};
  Series smooth =
      smoothed(fmt::format("training, moving mean of {} rounds", window), episodes, col("train_return"), window);
  smooth.band = "+/- sd of the window";
  Series eval{"greedy evaluation", {}, {}, {}, "95 % CI of the mean"};
  const auto er = col("eval_return"), eci = col("eval_return_ci95");
  for (size_t i = 0; i < er.size() && i < episodes.size(); ++i)
    if (std::isfinite(er[i])) {
      eval.x.push_back(episodes[i]);
      eval.y.push_back(er[i]);
      eval.sd.push_back(i < eci.size() && std::isfinite(eci[i]) ? eci[i] : 0.0);
    }
  std::vector<Series> series{raw, smooth, eval};
  const double x0 = episodes.front(), x1 = episodes.back();
  for (const auto& [name, value] : baselines)
    series.push_back(Series{fmt::format("{} (baseline, greedy evaluation)", name), {x0, x1}, {value, value}});
  plot_line_panels(
      {LinePanel{fmt::format("team return per episode ({} reward)", enum_name(cfg.env.reward_measure())), "team return",
                 series}},
      fmt::format("evaluations on the same {} seeds from {}", cfg.train.eval_episodes(), cfg.evaluate.seed()),
      "training episodes played", run_file(out_dir, RunFile::kReturnPlot), 900, 520, 1);
  std::vector<LinePanel> loss;
  loss.push_back(LinePanel{"DQN loss (mean per update)", "loss", {Series{"loss", episodes, col("loss")}}});
  const auto reward_loss = col("reward_loss");
  if (std::any_of(reward_loss.begin(), reward_loss.end(), [](double v) { return std::isfinite(v) && v != 0; }))
    loss.push_back(
        LinePanel{"reward head loss (before its weight)", "loss", {Series{"reward", episodes, reward_loss}}});
  loss.push_back(LinePanel{"mean |TD error|", "|TD error|", {Series{"|TD|", episodes, col("mean_abs_td")}}});
  loss.push_back(LinePanel{"mean Q of the batch", "Q", {Series{"Q", episodes, col("mean_q")}}});
  loss.push_back(
      LinePanel{"gradient norm (before clipping)", "norm", {Series{"grad norm", episodes, col("grad_norm")}}});
  plot_line_panels(loss, "DQN training, every loss term (mean over the round's updates)", "training episodes played",
                   run_file(out_dir, RunFile::kLossPlot), 420, 280, 3);
}

void EvaluationCurves::add(const PolicyEvaluation& ev, double transitions) {
  auto add = [&](Series& series, double y, double sd) {
    series.x.push_back(transitions);
    series.y.push_back(y);
    if (sd >= 0) series.sd.push_back(sd);
  };
  add(return_, ev.team_return.mean, ev.team_return.sd);
  add(accuracy_, ev.accuracy.mean, ev.accuracy.sd);
  add(mia_, ev.mia_accuracy, -1);
  add(path_, ev.path_length.mean, ev.path_length.sd);
}

void EvaluationCurves::plot(const std::string& path, int64_t episodes) const {
  plot_line_panels({LinePanel{"PoI classification accuracy", "accuracy (share of PoIs)", {accuracy_}, 0.0, 1.0},
                    LinePanel{"most-informative actions", "share of decisions", {mia_}, 0.0, 1.0},
                    LinePanel{"path length per episode", "path length (m)", {path_}},
                    LinePanel{"team return per episode", "team return", {return_}}},
                   fmt::format("greedy evaluation on {} episodes (mean +/- sd over episodes)", episodes),
                   "transitions stored", path);
}

}  // namespace m2as::trainers
