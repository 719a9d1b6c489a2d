// The evaluation's table, JSON and per-episode CSV (docs/design.md#metrics).
#include "m2as/trainers/evaluation/evaluation_report.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <utility>

#include "m2as/core/error.h"

#include "m2as/trainers/evaluation/statistics.h"

namespace m2as::trainers {
namespace {

// The episode fields of kPairedMetrics, in its order.
const double EpisodeOutcome::*const kPairedField[] = {&EpisodeOutcome::accuracy, &EpisodeOutcome::path_length,
                                                      &EpisodeOutcome::observations, &EpisodeOutcome::team_return,
                                                      &EpisodeOutcome::log_loss};

// A bin's mean, null when the bin is empty.
nlohmann::json numbers_or_null(const std::vector<double>& v) {
  auto j = nlohmann::json::array();
  for (double x : v) j.push_back(std::isnan(x) ? nlohmann::json(nullptr) : nlohmann::json(x));
  return j;
}

}  // namespace

std::optional<double> excess_travel(double path, double sweep_path, double clairvoyant_path) {
  const double span = sweep_path - clairvoyant_path;
  if (span == 0.0) return std::nullopt;
  return (path - clairvoyant_path) / span;
}

std::optional<double> excess_travel(const std::vector<PolicyEvaluation>& results, const PolicyEvaluation& r) {
  const PolicyEvaluation *sweep = nullptr, *clairvoyant = nullptr;
  for (const auto& e : results) {
    if (e.policy == "sweep") sweep = &e;
    if (e.policy == "clairvoyant") clairvoyant = &e;
  }
  if (!sweep || !clairvoyant) return std::nullopt;
  return excess_travel(r.path_length.mean, sweep->path_length.mean, clairvoyant->path_length.mean);
}

std::string evaluation_episodes_csv(const std::vector<PolicyEvaluation>& results) {
  std::string csv =
      "policy,episode,seed,team_return,accuracy,correct,objects,path_length,observations,joint_accuracy,log_loss,"
      "brier,class_information\n";
  for (const auto& r : results)
    for (size_t i = 0; i < r.outcomes.size(); ++i) {
      const auto& o = r.outcomes[i];
      csv += fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{}\n", r.policy, i + 1, o.seed, o.team_return, o.accuracy,
                         o.correct, o.objects, o.path_length, o.observations, o.joint_accuracy, o.log_loss, o.brier,
                         o.class_information);
    }
  return csv;
}

std::vector<PairedComparison> paired_comparisons(const std::vector<PolicyEvaluation>& results,
                                                 const std::string& reference, int resamples) {
  const auto ref = std::find_if(results.begin(), results.end(), [&](const auto& r) { return r.policy == reference; });
  if (ref == results.end())
    throw Error(fmt::format("paired differences: the reference '{}' was not evaluated", reference));
  const auto column = [](const PolicyEvaluation& r, size_t metric) {
    std::vector<double> v;
    for (const auto& o : r.outcomes) v.push_back(o.*kPairedField[metric]);
    return v;
  };
  std::vector<PairedComparison> out;
  for (const auto& r : results) {
    if (r.policy == reference) continue;
    bool same = r.outcomes.size() == ref->outcomes.size();
    for (size_t i = 0; same && i < r.outcomes.size(); ++i) same = r.outcomes[i].seed == ref->outcomes[i].seed;
    if (!same)
      throw Error(fmt::format("paired differences: '{}' and '{}' did not play the same episodes", r.policy, reference));
    PairedComparison c{reference, r.policy, {}};
    for (size_t m = 0; m < kPairedMetrics.size(); ++m)
      c.differences.push_back(paired_bootstrap(column(*ref, m), column(r, m), resamples, /*seed=*/m));
    out.push_back(std::move(c));
  }
  return out;
}

std::vector<PolicyEvaluation> read_evaluation_episodes(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot be read");
  std::string line;
  if (!std::getline(in, line)) throw Error(path + ": empty (an evaluation_episodes.csv has a header line)");
  std::vector<std::string> names;
  {
    std::stringstream header(line);
    for (std::string name; std::getline(header, name, ',');) names.push_back(name);
  }
  const auto column = [&](const std::string& name) {
    const auto it = std::find(names.begin(), names.end(), name);
    if (it == names.end()) throw Error(fmt::format("{}: no column '{}'", path, name));
    return static_cast<size_t>(it - names.begin());
  };
  const size_t policy = column("policy"), seed = column("seed");
  static const std::vector<std::pair<const char*, double EpisodeOutcome::*>> kColumns{
      {"accuracy", &EpisodeOutcome::accuracy},
      {"path_length", &EpisodeOutcome::path_length},
      {"observations", &EpisodeOutcome::observations},
      {"team_return", &EpisodeOutcome::team_return},
      {"log_loss", &EpisodeOutcome::log_loss},
      {"brier", &EpisodeOutcome::brier},
      {"class_information", &EpisodeOutcome::class_information},
      {"joint_accuracy", &EpisodeOutcome::joint_accuracy}};
  std::vector<size_t> at;
  for (const auto& [name, field] : kColumns) at.push_back(column(name));
  std::vector<PolicyEvaluation> out;
  for (int64_t row = 2; std::getline(in, line); ++row) {
    if (line.empty()) continue;
    std::vector<std::string> cells;
    std::stringstream ss(line);
    for (std::string cell; std::getline(ss, cell, ',');) cells.push_back(cell);
    if (cells.size() != names.size())
      throw Error(fmt::format("{}:{}: {} fields, the header has {}", path, row, cells.size(), names.size()));
    auto number = [&](size_t c) {
      try {
        size_t used = 0;
        const double v = std::stod(cells[c], &used);
        if (used != cells[c].size()) throw std::invalid_argument("trailing characters");
        return v;
      } catch (const std::exception&) {
        throw Error(fmt::format("{}:{}: column '{}': '{}' is not a number", path, row, names[c], cells[c]));
      }
    };
    if (out.empty() || out.back().policy != cells[policy]) {
      out.emplace_back();
      out.back().policy = cells[policy];
    }
    EpisodeOutcome o;
    o.seed = static_cast<uint64_t>(number(seed));
    for (size_t k = 0; k < kColumns.size(); ++k) o.*(kColumns[k].second) = number(at[k]);
    out.back().outcomes.push_back(o);
  }
  for (auto& r : out) r.episodes = static_cast<int64_t>(r.outcomes.size());
  return out;
}

std::vector<PairedComparison> pooled_comparisons(const std::vector<std::vector<PolicyEvaluation>>& runs,
                                                 const std::string& reference, int resamples) {
  if (runs.empty()) throw Error("pooled differences: no runs");
  const auto find = [](const std::vector<PolicyEvaluation>& run, const std::string& name) {
    const auto it = std::find_if(run.begin(), run.end(), [&](const auto& r) { return r.policy == name; });
    return it == run.end() ? nullptr : &*it;
  };
  std::vector<PairedComparison> out;
  for (const auto& candidate : runs.front()) {
    if (candidate.policy == reference) continue;
    std::vector<std::vector<double>> a(kPairedMetrics.size()), b(kPairedMetrics.size());
    std::vector<int64_t> cluster;
    bool everywhere = true;
    for (size_t r = 0; r < runs.size() && everywhere; ++r) {
      const auto* ref = find(runs[r], reference);
      if (!ref) throw Error(fmt::format("pooled differences: run {} has no '{}'", r + 1, reference));
      const auto* other = find(runs[r], candidate.policy);
      if (!other) {
        everywhere = false;
        break;
      }
      bool same = ref->outcomes.size() == other->outcomes.size();
      for (size_t i = 0; same && i < ref->outcomes.size(); ++i) same = ref->outcomes[i].seed == other->outcomes[i].seed;
      if (!same)
        throw Error(fmt::format("pooled differences: in run {}, '{}' and '{}' did not play the same episodes", r + 1,
                                candidate.policy, reference));
      for (size_t i = 0; i < ref->outcomes.size(); ++i) {
        for (size_t m = 0; m < kPairedMetrics.size(); ++m) {
          a[m].push_back(ref->outcomes[i].*kPairedField[m]);
          b[m].push_back(other->outcomes[i].*kPairedField[m]);
        }
        cluster.push_back(static_cast<int64_t>(r));
      }
    }
    if (!everywhere) continue;
    PairedComparison c{reference, candidate.policy, {}};
    for (size_t m = 0; m < kPairedMetrics.size(); ++m)
      c.differences.push_back(paired_bootstrap(a[m], b[m], resamples, /*seed=*/m, cluster));
    out.push_back(std::move(c));
  }
  return out;
}

nlohmann::json paired_json(const std::vector<PairedComparison>& comparisons, int resamples) {
  nlohmann::json j{{"resamples", resamples}, {"policies", nlohmann::json::object()}};
  if (!comparisons.empty()) j["reference"] = comparisons.front().reference;
  for (const auto& c : comparisons)
    for (size_t m = 0; m < kPairedMetrics.size(); ++m) {
      const auto& d = c.differences[m];
      j["policies"][c.policy][kPairedMetrics[m]] = {
          {"mean", d.mean}, {"ci95", {d.low, d.high}}, {"shown", d.shown()}, {"episodes", d.pairs}};
    }
  return j;
}

std::string paired_sentences(const std::vector<PairedComparison>& comparisons) {
  static const char* kLabel[] = {"accuracy", "path", "observations", "return", "log-loss"};
  static const char* kFormat[] = {"{} {:+.3f} [{:+.3f}, {:+.3f}]", "{} {:+.2f} m [{:+.2f}, {:+.2f}]",
                                  "{} {:+.2f} [{:+.2f}, {:+.2f}]", "{} {:+.3f} [{:+.3f}, {:+.3f}]",
                                  "{} {:+.3f} [{:+.3f}, {:+.3f}]"};
  std::string text;
  for (const auto& c : comparisons) {
    std::vector<std::string> parts, shown, not_shown;
    for (size_t m = 0; m < c.differences.size(); ++m) {
      const auto& d = c.differences[m];
      parts.push_back(fmt::format(fmt::runtime(kFormat[m]), kLabel[m], d.mean, d.low, d.high));
      (d.shown() ? shown : not_shown).push_back(kLabel[m]);
    }
    text += fmt::format("- {} − {}: {}; shown: {}; not shown: {}\n", c.reference, c.policy, fmt::join(parts, ", "),
                        shown.empty() ? "none" : fmt::format("{}", fmt::join(shown, ", ")),
                        not_shown.empty() ? "none" : fmt::format("{}", fmt::join(not_shown, ", ")));
  }
  return text;
}

std::string evaluation_table(const std::vector<PolicyEvaluation>& results) {
  std::string t =
      "| policy | PoI accuracy | path length (m) | excess travel | observations | team return | "
      "most-informative actions: gain | reward | (privileged gains) | estimator agreement: gain / reward | "
      "decisions |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|\n";
  auto share = [](double v) { return std::isnan(v) ? std::string("–") : fmt::format("{:.4f}", v); };
  for (const auto& r : results) {
    const auto excess = excess_travel(results, r);
    t += fmt::format(
        "| {} | {:.3f} ± {:.3f} | {:.2f} ± {:.2f} | {} | {:.2f} ± {:.2f} | {:.3f} ± {:.3f} | {} | {} | {} | {} / {} | "
        "{} |\n",
        r.policy, r.accuracy.mean, r.accuracy.sd, r.path_length.mean, r.path_length.sd,
        excess ? fmt::format("{:.3f}", *excess) : std::string("–"), r.observations.mean, r.observations.sd,
        r.team_return.mean, r.team_return.sd, share(r.mia_accuracy), share(r.mia_reward), share(r.mia_privileged),
        share(r.mia_ceiling), share(r.mia_reward_ceiling), r.decisions);
  }
  return t;
}

std::string calibration_table(const std::vector<PolicyEvaluation>& results) {
  std::string t =
      "| policy | class information per PoI (nats) | log-loss | Brier score | calibration error (ECE) | "
      "joint-classifier accuracy | compute per decision (ms) |\n"
      "|---|---|---|---|---|---|---|\n";
  for (const auto& r : results)
    t += fmt::format(
        "| {} | {:.3f} ± {:.3f} | {:.3f} ± {:.3f} | {:.3f} ± {:.3f} | {:.4f} | {:.3f} ± {:.3f} | {:.3f} |\n", r.policy,
        r.class_information.mean, r.class_information.sd, r.log_loss.mean, r.log_loss.sd, r.brier.mean, r.brier.sd,
        r.calibration.ece, r.joint_accuracy.mean, r.joint_accuracy.sd, r.decision_ms);
  return t;
}

nlohmann::json evaluation_json(const std::vector<PolicyEvaluation>& results, const EvaluationOptions& o,
                               int oracle_samples) {
  const auto stat = stat_json;
  auto number = [](double v) { return std::isnan(v) ? nlohmann::json(nullptr) : nlohmann::json(v); };
  nlohmann::json j;
  j["policies"] = nlohmann::json::object();
  for (const auto& r : results) {
    const auto excess = excess_travel(results, r);
    j["policies"][r.policy] = {{"episodes", r.episodes},
                               {"accuracy", stat(r.accuracy)},
                               {"path_length", stat(r.path_length)},
                               {"observations", stat(r.observations)},
                               {"team_return", stat(r.team_return)},
                               {"most_informative_action_accuracy", r.mia_accuracy},
                               {"most_informative_action_accuracy_privileged", number(r.mia_privileged)},
                               {"most_informative_action_accuracy_reward", r.mia_reward},
                               {"estimator_agreement", number(r.mia_ceiling)},
                               {"estimator_agreement_reward", number(r.mia_reward_ceiling)},
                               {"decisions", r.decisions},
                               {"excess_travel", excess ? nlohmann::json(*excess) : nlohmann::json(nullptr)},
                               {"joint_accuracy", stat(r.joint_accuracy)},
                               {"log_loss", stat(r.log_loss)},
                               {"brier", stat(r.brier)},
                               {"class_information", stat(r.class_information)},
                               {"observations_per_poi_by_class", numbers_or_null(r.observations_per_poi)},
                               {"calibration",
                                {{"ece", r.calibration.ece},
                                 {"count", r.calibration.count},
                                 {"confidence", numbers_or_null(r.calibration.confidence)},
                                 {"accuracy", numbers_or_null(r.calibration.accuracy)}}}};
  }
  j["evaluation_seed"] = o.seed();
  j["mia_ratio"] = o.mia_ratio();
  j["mia_threshold"] = o.mia_threshold();
  j["oracle_samples"] = oracle_samples;
  j["gain_lattice"] = o.gain_lattice();
  return j;
}

}  // namespace m2as::trainers
