// `m2as evaluate` (docs/design.md#evaluation): a trained run against the baselines, into an evaluation folder.
#include "m2as/trainers/rl/evaluate_run.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <filesystem>

#include "m2as/agents/policy_registry.h"
#include "m2as/core/atomic_file.h"
#include "m2as/core/error.h"
#include "m2as/data/dataset.h"
#include "m2as/trainers/evaluation/episode_seeds.h"
#include "m2as/trainers/evaluation/evaluation_report.h"
#include "m2as/trainers/evaluation/policy_evaluation.h"
#include "m2as/trainers/plot/plot.h"
#include "m2as/trainers/rl/rl_checkpoint.h"
#include "m2as/trainers/run/progress.h"
#include "m2as/trainers/run/provenance.h"
#include "m2as/trainers/run/run_folder.h"

namespace fs = std::filesystem;

namespace m2as::trainers {

std::string default_reference(const std::vector<std::string>& policies) {
  if (std::find(policies.begin(), policies.end(), "dqn") != policies.end()) return "dqn";
  return policies.empty() ? std::string() : policies.front();
}

namespace {

// The reliability diagram of every policy's final class beliefs (docs/design.md#metrics).
void plot_calibration(const std::vector<PolicyEvaluation>& results, const std::string& path) {
  LinePanel panel{"share right against confidence, per bin of 0.1", "share of PoIs right", {}, 0.0, 1.0};
  panel.series.push_back({"calibrated", {0.0, 1.0}, {0.0, 1.0}});
  for (const auto& r : results) {
    Series s{fmt::format("{} (ECE {:.3f})", r.policy, r.calibration.ece), {}, {}};
    for (size_t b = 0; b < r.calibration.count.size(); ++b)
      if (r.calibration.count[b] > 0) {
        s.x.push_back(r.calibration.confidence[b]);
        s.y.push_back(r.calibration.accuracy[b]);
      }
    panel.series.push_back(std::move(s));
  }
  plot_line_panels({panel}, "Calibration of the final class beliefs", "confidence: the belief of the arg max class",
                   path, 720, 480, 1);
}

}  // namespace

std::string run_evaluate(const std::string& checkpoint, const std::vector<std::string>& policies, int64_t episodes,
                         const std::string& out_dir, const std::string& decisions_out,
                         const std::vector<std::string>& sets, const std::string& reference_name) {
  const std::string reference = reference_name.empty() ? default_reference(policies) : reference_name;
  if (std::find(policies.begin(), policies.end(), reference) == policies.end())
    throw Error(fmt::format("evaluate: the reference '{}' is not among the policies evaluated", reference));
  // A --decisions-out that cannot be written is refused before the episodes are played.
  if (!decisions_out.empty()) check_output_file(decisions_out, "--decisions-out");
  const auto ckpt = RLCheckpoint::read(checkpoint);
  const auto run = ckpt.restore(sets);
  const auto& cfg = run.config;
  torch::set_num_threads(cfg.threads);
  const auto context = agents::PolicyContext()
                           .network(run.agent->online())
                           .seed(cfg.seed)
                           .threshold(cfg.evaluate.mia_threshold())
                           .travel_cost(cfg.env.travel_cost())
                           .reward_scale(cfg.env.reward_scale());
  std::vector<std::unique_ptr<agents::Policy>> made;
  for (const auto& name : policies) made.push_back(agents::make_policy(name, context));
  make_folder(out_dir);
  auto env = run.make_env(cfg.evaluate.num_envs());
  auto eo = cfg.evaluate;
  if (episodes > 0) eo.episodes(episodes);
  std::vector<PolicyEvaluation> results;
  for (auto& policy : made) {
    const auto t0 = std::chrono::steady_clock::now();
    const bool record = policy->name() == "dqn" && !decisions_out.empty();
    DecisionRecorder recorder;
    results.push_back(
        evaluate_policy(env, *policy, run.classifier, eo,
                        record ? std::vector<RolloutObserver*>{&recorder} : std::vector<RolloutObserver*>{}));
    fmt::print(stderr, "evaluate: {} on {} episodes in {:.1f} s\n", policy->name(), eo.episodes(), seconds_since(t0));
    if (record) {
      check_output_file(decisions_out, "--decisions-out", /*create=*/true);
      data::save_dataset(recorder.dataset(), decisions_out);
    }
  }
  const auto table = evaluation_table(results) + "\n" + calibration_table(results);
  auto json = evaluation_json(results, eo, cfg.env.oracle_samples());
  if (run.belief.defined()) {
    const auto p = run.belief.log_prior().exp();
    json["class_entropy"] = -(p * run.belief.log_prior()).nan_to_num(0.0).sum().item<double>();
  }
  const auto paired = paired_comparisons(results, reference);
  std::string paired_text;
  if (!paired.empty()) {
    json["paired"] = paired_json(paired);
    paired_text = fmt::format(
        "\nPaired differences on the same {} episodes, {} − policy: mean [95 % bootstrap interval, 10 000 resamples "
        "of the episodes]. A difference whose interval holds 0 is not shown.\n\n{}",
        eo.episodes(), reference, paired_sentences(paired));
  }
  const std::string entropy_text =
      json.contains("class_entropy")
          ? fmt::format(
                "\nA PoI's class holds H(C) = {:.3f} nats under the prior: the most its observations can add, "
                "in expectation.\n",
                json["class_entropy"].get<double>())
          : std::string();
  const auto provenance = run_provenance({{"checkpoint", checkpoint}}, cfg.threads);  // reads the file once
  const auto& input = provenance["inputs"][0];
  json["checkpoint"] = {{"path", checkpoint},
                        {"absolute_path", input.value("absolute_path", checkpoint)},
                        {"round", ckpt.round()},
                        {"sha256", input["sha256"]}};
  json["sets"] = sets;
  // The block the episodes lie in (docs/design.md#episode-blocks).
  const uint64_t last_seed = eo.seed() + static_cast<uint64_t>(eo.episodes()) - 1;
  const std::string block = seed_block(eo.seed()) == seed_block(last_seed) ? seed_block(eo.seed()) : "mixed";
  json["split"] = {{"block", block},
                   {"first_seed", eo.seed()},
                   {"last_seed", last_seed},
                   {"training_below", kFirstEvaluationSeed},
                   {"validation_from", kFirstValidationSeed},
                   {"test_from", kFirstTestSeed}};
  json["episodes_csv"] = kEvaluationEpisodes;
  write_file_atomic((fs::path(out_dir) / kEvaluationEpisodes).string(), evaluation_episodes_csv(results));
  write_file_atomic((fs::path(out_dir) / kEvaluationJson).string(), json.dump(2) + "\n");
  plot_calibration(results, (fs::path(out_dir) / kEvaluationCalibration).string());
  write_run_provenance(out_dir, provenance, false);
  write_file_atomic(
      (fs::path(out_dir) / kEvaluationTable).string(),
      fmt::format("Evaluation of {} (round {}) on {} episodes of the {} block (seeds from {}), mean ± sd over "
                  "episodes{}; 95 % "
                  "confidence intervals of the means are in evaluation.json, every episode in "
                  "evaluation_episodes.csv.\n"
                  "Decisions are judged by belief gains from {}; the estimator agreement is the share "
                  "of decisions where greedy on a second estimate ({}) is most informative by them.\n\n{}",
                  checkpoint, ckpt.round(), eo.episodes(), block, eo.seed(),
                  sets.empty() ? "" : fmt::format(", with --set {}", fmt::join(sets, " ")),
                  eo.gain_lattice() > 0 ? fmt::format("a lattice rule of {} points per candidate", eo.gain_lattice())
                                        : fmt::format("{} random draws per candidate", cfg.env.oracle_samples()),
                  eo.gain_lattice() > 0 ? std::string("another shift of the lattice") : std::string("other draws"),
                  table) +
          entropy_text + paired_text);
  return table + paired_text;
}

}  // namespace m2as::trainers
