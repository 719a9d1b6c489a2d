// `m2as evaluate` (docs/design.md#evaluation): a trained run against the baselines, into an evaluation folder.
#include "m2as/trainers/rl/evaluate_run.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <set>

#include "m2as/agents/policy_registry.h"
#include "m2as/core/atomic_file.h"
#include "m2as/core/error.h"
#include "m2as/data/dataset.h"
#include "m2as/envs/world/modality.h"
#include "m2as/trainers/evaluation/episode_seeds.h"
#include "m2as/trainers/evaluation/evaluation_report.h"
#include "m2as/trainers/evaluation/policy_evaluation.h"
#include "m2as/trainers/plot/plot.h"
#include "m2as/trainers/rl/rl_checkpoint.h"
#include "m2as/trainers/rl/train.h"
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

namespace {

// Where the evaluated run came from, for the files: the inputs whose SHA-256 run.json records (role, path), the
// title of evaluation.md and what evaluation.json says of it.
struct EvaluatedSource {
  std::vector<RunInput> inputs;
  std::string title;
  int64_t round = 0;
};

// The evaluation of `run` into out_dir (run_evaluate's body after the run is restored).
std::string evaluate_into(const TrainedRun& run, const EvaluatedSource& source,
                          const std::vector<std::string>& policies, const std::vector<agents::Policy*>& extra,
                          int64_t episodes, const std::string& out_dir, const std::string& decisions_out,
                          const std::vector<std::string>& sets, const std::string& reference) {
  const auto& cfg = run.config;
  torch::set_num_threads(cfg.threads);
  const auto context = run.policy_context();
  std::vector<std::unique_ptr<agents::Policy>> made;
  for (const auto& name : policies) made.push_back(agents::make_policy(name, context));
  std::vector<agents::Policy*> playing;
  for (auto& p : made) playing.push_back(p.get());
  for (auto* p : extra) playing.push_back(p);
  make_folder(out_dir);
  auto env = run.make_env(cfg.evaluate.num_envs());
  auto eo = cfg.evaluate;
  if (episodes > 0) eo.episodes(episodes);
  std::vector<PolicyEvaluation> results;
  for (auto* policy : playing) {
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
  const auto provenance = run_provenance(source.inputs, cfg.threads);  // reads each file once
  for (size_t i = 0; i < source.inputs.size(); ++i) {
    const auto& [role, path] = source.inputs[i];
    const auto& input = provenance["inputs"][i];
    nlohmann::json entry = {
        {"path", path}, {"absolute_path", input.value("absolute_path", path)}, {"sha256", input["sha256"]}};
    if (role == "checkpoint") entry["round"] = source.round;
    json[role] = entry;
  }
  if (!run.agent) json["config"] = cfg.resolved_yaml;
  json["sets"] = sets;
  // decide_in_turn (docs/design.md#in-turn): the order in which the robots decide within a joint step.
  std::vector<std::string> order;
  if (cfg.env.decide_in_turn())
    for (auto m : cfg.env.world().robots().modalities()) order.push_back(envs::modality_name(m));
  if (!order.empty()) json["decide_in_turn"] = order;
  // The block the episodes lie in (docs/design.md#episode-blocks).
  const uint64_t last_seed = eo.seed() + static_cast<uint64_t>(eo.episodes()) - 1;
  const std::string block = episodes_block(eo.seed(), eo.episodes());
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
      fmt::format("Evaluation of {} on {} episodes of the {} block (seeds from {}), mean ± sd over "
                  "episodes{}; 95 % "
                  "confidence intervals of the means are in evaluation.json, every episode in "
                  "evaluation_episodes.csv.\n"
                  "Decisions are judged by belief gains from {}; the estimator agreement is the share "
                  "of decisions where greedy on a second estimate ({}) is most informative by them.\n\n{}",
                  source.title, eo.episodes(), block, eo.seed(),
                  sets.empty() ? "" : fmt::format(", with --set {}", fmt::join(sets, " ")),
                  eo.gain_lattice() > 0 ? fmt::format("a lattice rule of {} points per candidate", eo.gain_lattice())
                                        : fmt::format("{} random draws per candidate", cfg.env.oracle_samples()),
                  eo.gain_lattice() > 0 ? std::string("another shift of the lattice") : std::string("other draws"),
                  table) +
          (order.empty() ? std::string()
                         : fmt::format("\nThe robots decide in turn within each joint step ({}), each seeing the PoIs "
                                       "the robots before it chose.\n",
                                       fmt::join(order, ", "))) +
          entropy_text + paired_text);
  return table + paired_text;
}

// The names of the policies played, registry names first: m2as::Error for a name given twice or a reference
// not among them; the reference (default_reference when empty).
std::string checked_reference(const std::vector<std::string>& policies, const std::vector<agents::Policy*>& extra,
                              const std::string& reference_name) {
  std::vector<std::string> names = policies;
  for (const auto* p : extra) {
    if (!p) throw Error("evaluate: a policy given is null");
    names.push_back(p->name());
  }
  if (names.empty()) throw Error("evaluate: no policy to evaluate");
  for (size_t i = 0; i < names.size(); ++i)
    for (size_t j = 0; j < i; ++j)
      if (names[i] == names[j]) throw Error(fmt::format("evaluate: the policy '{}' is given twice", names[i]));
  const std::string reference = reference_name.empty() ? default_reference(names) : reference_name;
  if (std::find(names.begin(), names.end(), reference) == names.end())
    throw Error(fmt::format("evaluate: the reference '{}' is not among the policies evaluated", reference));
  return reference;
}

}  // namespace

std::string run_evaluate(const std::string& checkpoint, const std::vector<std::string>& policies, int64_t episodes,
                         const std::string& out_dir, const std::string& decisions_out,
                         const std::vector<std::string>& sets, const std::string& reference_name,
                         const std::vector<agents::Policy*>& extra) {
  const std::string reference = checked_reference(policies, extra, reference_name);
  // A --decisions-out that cannot be written is refused before the episodes are played.
  if (!decisions_out.empty()) check_output_file(decisions_out, "--decisions-out");
  const auto ckpt = RLCheckpoint::read(checkpoint);
  const auto run = ckpt.restore(sets);
  return evaluate_into(
      run, {{{"checkpoint", checkpoint}}, fmt::format("{} (round {})", checkpoint, ckpt.round()), ckpt.round()},
      policies, extra, episodes, out_dir, decisions_out, sets, reference);
}

std::string run_evaluate_untrained(const RLConfig& config, const std::string& vae_checkpoint,
                                   const std::vector<std::string>& policies, const std::vector<agents::Policy*>& extra,
                                   int64_t episodes, const std::string& out_dir, const std::string& reference_name) {
  const std::string reference = checked_reference(policies, extra, reference_name);
  if (std::find(policies.begin(), policies.end(), "dqn") != policies.end())
    throw Error("evaluate: 'dqn' needs a trained run (an RL checkpoint), not an M2VAE and a config");
  const auto run = untrained_run(config, vae_checkpoint);
  return evaluate_into(run, {{{"vae", vae_checkpoint}}, fmt::format("policies on the M2VAE {}", vae_checkpoint), 0},
                       policies, extra, episodes, out_dir, "", {}, reference);
}

std::string run_compare(const std::vector<std::string>& evaluations, const std::string& reference,
                        const std::string& out_dir,
                        const std::vector<std::pair<std::string, std::vector<std::string>>>& others) {
  if (evaluations.size() < 2) throw Error("compare: give at least two evaluation folders (--evaluations A,B,...)");
  for (const auto& [name, dirs] : others)
    if (dirs.size() != evaluations.size())
      throw Error(fmt::format("compare: --add {}: {} folders for {} runs (one per run, in the same order)", name,
                              dirs.size(), evaluations.size()));
  std::vector<std::vector<PolicyEvaluation>> runs;
  nlohmann::json sources = nlohmann::json::array();
  std::set<std::string> blocks;
  for (const auto& dir : evaluations) {
    runs.push_back(read_evaluation_episodes((fs::path(dir) / kEvaluationEpisodes).string()));
    nlohmann::json e;
    try {
      std::ifstream in(fs::path(dir) / kEvaluationJson);
      e = nlohmann::json::parse(in);
    } catch (const std::exception& ex) {
      throw Error(fmt::format("compare: {}: no readable {} ({})", dir, kEvaluationJson, ex.what()));
    }
    const std::string block = e.contains("split") ? e["split"].value("block", "?") : "?";
    blocks.insert(block);
    sources.push_back({{"folder", dir}, {"checkpoint", e.value("checkpoint", nlohmann::json())}, {"block", block}});
  }
  // Each added name: the reference policy of its folder for that run, renamed.
  for (const auto& [name, dirs] : others)
    for (size_t r = 0; r < dirs.size(); ++r) {
      const auto path = (fs::path(dirs[r]) / kEvaluationEpisodes).string();
      auto theirs = read_evaluation_episodes(path);
      const auto it = std::find_if(theirs.begin(), theirs.end(), [&](const auto& p) { return p.policy == reference; });
      if (it == theirs.end()) throw Error(fmt::format("compare: {}: no '{}' rows", path, reference));
      it->policy = name;
      runs[r].push_back(*it);
    }
  const auto pooled = pooled_comparisons(runs, reference);
  make_folder(out_dir);
  // Per policy, the mean over runs of each run's mean, ± the sd over runs.
  std::string table =
      "| policy | runs | PoI accuracy | path length (m) | observations | team return | log-loss | class information "
      "per PoI (nats) |\n|---|---|---|---|---|---|---|---|\n";
  nlohmann::json means;
  for (const auto& first : runs.front()) {
    std::vector<std::vector<double>> per_run(6);
    for (const auto& run : runs)
      for (const auto& r : run) {
        if (r.policy != first.policy) continue;
        double sums[6] = {0, 0, 0, 0, 0, 0};
        for (const auto& o : r.outcomes) {
          sums[0] += o.accuracy, sums[1] += o.path_length, sums[2] += o.observations;
          sums[3] += o.team_return, sums[4] += o.log_loss, sums[5] += o.class_information;
        }
        for (int k = 0; k < 6; ++k) per_run[k].push_back(sums[k] / static_cast<double>(r.outcomes.size()));
      }
    std::vector<Stat> st;
    for (const auto& v : per_run) st.push_back(stat_of(v));
    static const char* kNames[] = {"accuracy",    "path_length", "observations",
                                   "team_return", "log_loss",    "class_information"};
    for (int k = 0; k < 6; ++k) means[first.policy][kNames[k]] = {{"mean", st[k].mean}, {"sd_over_runs", st[k].sd}};
    means[first.policy]["runs"] = per_run[0].size();
    table += fmt::format(
        "| {} | {} | {:.3f} ± {:.3f} | {:.2f} ± {:.2f} | {:.2f} ± {:.2f} | {:.3f} ± {:.3f} | {:.3f} ± "
        "{:.3f} | {:.3f} ± {:.3f} |\n",
        first.policy, per_run[0].size(), st[0].mean, st[0].sd, st[1].mean, st[1].sd, st[2].mean, st[2].sd, st[3].mean,
        st[3].sd, st[4].mean, st[4].sd, st[5].mean, st[5].sd);
  }
  nlohmann::json json{{"reference", reference},
                      {"runs", sources},
                      {"blocks", std::vector<std::string>(blocks.begin(), blocks.end())},
                      {"means", means},
                      {"paired", paired_json(pooled)}};
  const std::string md = fmt::format(
      "Comparison over {} runs ({} block{}): each policy's mean over runs ± the sd over runs, then the paired "
      "differences {} − policy on the same episodes, pooled over the runs, with 95 % two-stage bootstrap intervals "
      "(10 000 resamples: runs with replacement, then episodes within each drawn run). A difference whose interval "
      "holds 0 is not shown.\n\n{}\n{}",
      runs.size(), fmt::join(blocks, ", "), blocks.size() > 1 ? "s: mixed" : "", reference, table,
      paired_sentences(pooled));
  write_file_atomic((fs::path(out_dir) / "comparison.json").string(), json.dump(2) + "\n");
  write_file_atomic((fs::path(out_dir) / "comparison.md").string(), md);
  return md;
}

}  // namespace m2as::trainers
