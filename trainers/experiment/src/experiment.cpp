// `m2as experiment`: settings × seeds trained, evaluated and summarised over seeds
// (docs/design.md#evaluation).
#include "m2as/trainers/experiment/experiment.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "m2as/agents/policy_registry.h"
#include "m2as/core/atomic_file.h"
#include "m2as/core/error.h"
#include "m2as/trainers/evaluation/evaluation_report.h"
#include "m2as/trainers/evaluation/statistics.h"
#include "m2as/trainers/plot/plot.h"
#include "m2as/trainers/rl/curiosity_probe.h"
#include "m2as/trainers/rl/evaluate_run.h"
#include "m2as/trainers/rl/rl_checkpoint.h"
#include "m2as/trainers/rl/rl_config.h"
#include "m2as/trainers/rl/train.h"
#include "m2as/trainers/run/config.h"
#include "m2as/trainers/run/metrics_log.h"
#include "m2as/trainers/run/progress.h"
#include "m2as/trainers/vae/pretrain_config.h"
#include "m2as/trainers/vae/vae_checkpoint.h"

namespace fs = std::filesystem;

namespace m2as::trainers {
namespace {

// The run's configuration as `m2as train --config C --set … --seed s` would read it.
RLConfig setting_config(const ExperimentSetting& s, int64_t seed) {
  Config c = Config::load(s.config, s.sets);
  c.apply_override(fmt::format("seed={}", seed));
  return read_rl_config(c);
}

// The setting named `name` (read_experiment has checked that it is one).
const ExperimentSetting& named_setting(const ExperimentSpec& spec, const std::string& name) {
  return *std::find_if(spec.settings.begin(), spec.settings.end(),
                       [&](const ExperimentSetting& s) { return s.name == name; });
}

// The setting with env.state_icm set to `checkpoint` and env.state_features to the feature size of `spec`'s setting
// it names (state_icm_from; as given when empty).
ExperimentSetting with_state_icm(const ExperimentSpec& spec, ExperimentSetting s, const std::string& checkpoint) {
  if (s.state_icm_from.empty()) return s;
  const auto features =
      setting_config(named_setting(spec, s.state_icm_from), spec.seeds[0]).curiosity.options().icm().feature_dim();
  s.sets.push_back("env.state_icm=" + checkpoint);
  s.sets.push_back(fmt::format("env.state_features={}", features));
  return s;
}

// One training run of a setting: the M²VAE (index into spec.vaes) and the seed.
struct RunKey {
  size_t vae = 0;
  int64_t seed = 0;
};

// A setting's runs, M²VAE by M²VAE, seeds in file order.
std::vector<RunKey> run_keys(const ExperimentSpec& spec) {
  std::vector<RunKey> keys;
  for (size_t j = 0; j < spec.vaes.size(); ++j)
    for (int64_t seed : spec.seeds) keys.push_back({j, seed});
  return keys;
}

// out/<setting>, or out/<setting>/vae-<j> with several M²VAEs: the folder of one M²VAE's seeds
// and baselines.
fs::path vae_dir(const ExperimentSpec& spec, const std::string& out, const ExperimentSetting& s, size_t vae) {
  const auto dir = fs::path(out) / s.name;
  return spec.vaes.size() == 1 ? dir : dir / fmt::format("vae-{}", vae);
}

fs::path run_dir(const ExperimentSpec& spec, const std::string& out, const ExperimentSetting& s, const RunKey& k) {
  return vae_dir(spec, out, s, k.vae) / fmt::format("seed-{}", k.seed);
}

// The checkpoint whose ICM fills the state of `s`'s run `k` (state_icm_from: that setting's run of the same M²VAE and
// seed); "" without.
std::string source_checkpoint(const ExperimentSpec& spec, const std::string& out, const ExperimentSetting& s,
                              const RunKey& k) {
  if (s.state_icm_from.empty()) return "";
  return (run_dir(spec, out, named_setting(spec, s.state_icm_from), k) / run_file_name(RunFile::kCheckpoint)).string();
}

// The episodes an evaluation is on: the experiment's own (a run's eval/, the baselines/ beside the seeds) or a
// transfer block's (transfer-NAME/, baselines-NAME/, with its --set overrides).
struct Block {
  std::string name;  // empty: the experiment's own
  std::vector<std::string> sets;
  std::string eval() const { return name.empty() ? "eval" : "transfer-" + name; }
  std::string baselines() const { return name.empty() ? "baselines" : "baselines-" + name; }
};

fs::path baselines_dir(const ExperimentSpec& spec, const std::string& out, const ExperimentSetting& s, size_t vae,
                       const Block& block = {}) {
  return vae_dir(spec, out, s, vae) / block.baselines();
}

fs::path run_evaluation(const fs::path& dir, const Block& block = {}) { return dir / block.eval() / kEvaluationJson; }

bool finished(const fs::path& dir) { return fs::exists(run_evaluation(dir)); }

// A folder that already holds a run must hold this configuration's. The stored configuration is
// read again by this version, so that a run made before an option existed (its default filled in
// now) counts as the same.
void check_same_config(const fs::path& dir, const RLConfig& cfg) {
  const auto ckpt = dir / run_file_name(RunFile::kCheckpoint);
  if (!fs::exists(ckpt)) return;
  if (stored_config_as_read_now(RLCheckpoint::read(ckpt.string()).config_yaml(), ckpt.string()) != cfg.resolved_yaml)
    throw Error(
        fmt::format("{}: holds a run of another configuration than the experiment's (remove the folder or "
                    "use another --out)",
                    dir.string()));
}

nlohmann::json read_json(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw Error(path.string() + ": cannot be read");
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("{}: not an evaluation ({})", path.string(), e.what()));
  }
}

double number(const nlohmann::json& j) { return j.is_number() ? j.get<double>() : std::nan(""); }

// The figures of one policy in an evaluation.json.
std::map<std::string, double> figures(const nlohmann::json& p) {
  return {{"accuracy", number(p.at("accuracy").at("mean"))},
          {"path_length", number(p.at("path_length").at("mean"))},
          {"observations", number(p.at("observations").at("mean"))},
          {"team_return", number(p.at("team_return").at("mean"))},
          {"mia_gain", number(p.at("most_informative_action_accuracy"))},
          {"mia_reward", number(p.value("most_informative_action_accuracy_reward", nlohmann::json()))},
          {"agreement", number(p.value("estimator_agreement", nlohmann::json()))},
          {"agreement_reward", number(p.value("estimator_agreement_reward", nlohmann::json()))}};
}

const std::vector<std::string> kFigures{"accuracy", "path_length", "observations", "team_return",
                                        "mia_gain", "mia_reward",  "agreement",    "agreement_reward"};

// A setting name is a folder name and one level of the file's dotted keys (settings.NAME.config).
void check_setting_name(const std::string& name, const std::string& where) {
  if (name.empty() ||
      name.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-") != std::string::npos)
    throw Error(where + ": a name is a folder name of letters, digits, '_' and '-' (no '.': l0_4, not l0.4)");
}

// One setting's learnt team over its finished seeds and the baselines of its folder: the report's
// rows, its entry of summary.json and its points of the plots.
class SettingReport {
 public:
  SettingReport(const ExperimentSpec& spec, const ExperimentSetting& s, const std::string& out, const Block& block = {})
      : s_(s) {
    for (const auto& key : run_keys(spec)) {
      const auto dir = run_dir(spec, out, s, key);
      if (!fs::exists(run_evaluation(dir, block))) continue;
      runs_.push_back(spec.vaes.size() == 1 ? fmt::format("{}", key.seed) : fmt::format("{}/{}", key.vae, key.seed));
      const auto f = figures(read_json(run_evaluation(dir, block)).at("policies").at("dqn"));
      for (const auto& k : kFigures) values_[k].push_back(f.at(k));
      const auto metrics = (dir / run_file_name(RunFile::kMetrics)).string();
      for (const auto& [round, v] : read_csv_column_by_row(metrics, "eval_return")) ret_[round].push_back(v);
      for (const auto& [round, v] : read_csv_column_by_row(metrics, "eval_accuracy")) acc_[round].push_back(v);
      for (const auto& [round, v] : read_csv_column_by_row(metrics, "eval_mia_accuracy")) mia_[round].push_back(v);
      add_probe(metrics);
    }
    // The baselines' figures, averaged over the M²VAEs whose baselines have been evaluated.
    std::map<std::string, int> count;
    for (size_t j = 0; j < spec.vaes.size(); ++j) {
      const auto base_json = baselines_dir(spec, out, s, j, block) / kEvaluationJson;
      if (!fs::exists(base_json)) continue;
      const auto evaluation = read_json(base_json);  // the loop below runs over a part of it
      for (const auto& [name, p] : evaluation.at("policies").items()) {
        auto& sum = base_[name];
        for (const auto& [k, v] : figures(p)) sum[k] += v;
        ++count[name];
      }
    }
    for (auto& [name, f] : base_)
      for (auto& [k, v] : f) v /= count.at(name);
  }

  bool empty() const { return runs_.empty(); }

  // Excess travel from this setting's sweep and clairvoyant rows, when evaluated.
  double excess(double path) const {
    if (!base_.count("sweep") || !base_.count("clairvoyant")) return std::nan("");
    const auto e = excess_travel(path, base_.at("sweep").at("path_length"), base_.at("clairvoyant").at("path_length"));
    return e ? *e : std::nan("");
  }

  // Its rows of summary.md and its entry of summary.json.
  std::string rows(nlohmann::json& js) const {
    auto cell = [](const Stat& m, int decimals) {
      if (std::isnan(m.mean)) return std::string("–");
      return fmt::format("{:.{}f} ± {:.{}f}", m.mean, decimals, m.sd, decimals);
    };
    const auto ex_text = [](double e) { return std::isnan(e) ? std::string("–") : fmt::format("{:.2f}", e); };
    js["config"] = s_.config;
    js["set"] = s_.sets;
    js["runs"] = runs_;
    for (const auto& k : kFigures) {
      const auto m = stat_of(values_.at(k));
      js["dqn"][k] = {{"mean", std::isnan(m.mean) ? nlohmann::json(nullptr) : nlohmann::json(m.mean)},
                      {"sd", std::isnan(m.sd) ? nlohmann::json(nullptr) : nlohmann::json(m.sd)},
                      {"per_seed", values_.at(k)}};
    }
    const auto path = stat_of(values_.at("path_length"));
    const double ex = excess(path.mean);
    js["dqn"]["excess_travel"] = std::isnan(ex) ? nlohmann::json(nullptr) : nlohmann::json(ex);
    const auto lowest = [&](const char* k) { return *std::min_element(values_.at(k).begin(), values_.at(k).end()); };
    std::string md =
        fmt::format("| {} | dqn | {} | {} | {} | {} | {} | {} | {} | {:.3f} / {:.3f} | {} |\n", s_.name,
                    cell(stat_of(values_.at("accuracy")), 3), cell(path, 1), ex_text(ex),
                    cell(stat_of(values_.at("observations")), 2), cell(stat_of(values_.at("team_return")), 3),
                    cell(stat_of(values_.at("mia_gain")), 3), cell(stat_of(values_.at("mia_reward")), 3),
                    lowest("agreement"), lowest("agreement_reward"), fmt::join(runs_, ", "));
    for (const auto& [name, f] : base_) {
      js["baselines"][name] = f;
      md += fmt::format("| {} | {} | {:.3f} | {:.1f} | {} | {:.2f} | {:.3f} | {:.3f} | {:.3f} | {:.3f} / {:.3f} | |\n",
                        s_.name, name, f.at("accuracy"), f.at("path_length"), ex_text(excess(f.at("path_length"))),
                        f.at("observations"), f.at("team_return"), f.at("mia_gain"), f.at("mia_reward"),
                        f.at("agreement"), f.at("agreement_reward"));
    }
    return md;
  }

  // Its points of pareto.png (a baseline once over all settings: accuracy and path do not depend
  // on the setting's reward) and its curves of curves.png.
  void add_points(std::vector<Series>& pareto, std::set<std::string>& baseline_points) const {
    for (const auto& [name, f] : base_)
      if (baseline_points.insert(name).second) pareto.push_back({name, {f.at("path_length")}, {f.at("accuracy")}});
    pareto.push_back(
        {s_.name + " (dqn)", {stat_of(values_.at("path_length")).mean}, {stat_of(values_.at("accuracy")).mean}});
  }

  // Boredom (docs/design.md#curiosity): with the ICM, its raw reward on the run's fixed probe of first observations at
  // each evaluation as a share of the first evaluation's, and the same for the probe's class information (the KL's
  // reward). summary.md's sentence, summary.json's entry and boredom.png's curves (mean and 95 % CI over runs against
  // the transitions stored).
  bool has_probe() const { return !probe_icm_.empty(); }
  std::string boredom(nlohmann::json& js) const {
    if (!has_probe()) return "";
    const auto icm = stat_of(last_icm_), kl = stat_of(last_kl_), info = stat_of(probe_information_);
    js["icm_reward_last_over_first"] = stat_json(icm);
    js["class_information_last_over_first"] = stat_json(kl);
    js["icm_reward_first"] = stat_json(stat_of(probe_first_));
    js["class_information"] = stat_json(info);
    const auto ci = [&](const Stat& x, size_t n) {
      return n > 1 ? fmt::format("95 % CI {:.3f} to {:.3f}, {} runs", x.mean - x.ci95, x.mean + x.ci95, n)
                   : std::string("one run");
    };
    std::string used;
    if (!last_used_.empty()) {
      const auto u = stat_of(last_used_);
      js["icm_reward_used_last_over_first"] = stat_json(u);
      used = fmt::format("; the reward it pays the DQN for them (normalised), {:.3f} × ({})", u.mean,
                         ci(u, last_used_.size()));
    }
    return fmt::format(
        "- {}: the ICM's raw reward on the probe at each run's last evaluation is {:.3f} × its first evaluation's "
        "({}){}; the KL's reward of the same observations, their class information ({:.3f} nats), is {:.3f} × (the "
        "frozen M²VAE and class belief fix it)\n",
        s_.name, icm.mean, ci(icm, last_icm_.size()), used, info.mean, kl.mean);
  }
  void add_boredom(LinePanel& panel) const {
    if (!has_probe()) return;
    const std::string kl_name = "class KL of the same observations (every arm)";
    const bool kl_drawn =
        std::any_of(panel.series.begin(), panel.series.end(), [&](const Series& c) { return c.name == kl_name; });
    for (const auto* by : {&probe_icm_, &probe_used_, &probe_kl_}) {
      if (by->empty() || (by == &probe_kl_ && kl_drawn)) continue;  // the frozen model's: one line for all
      Series c{by == &probe_icm_    ? s_.name + " ICM raw"
               : by == &probe_used_ ? s_.name + " ICM paid"
                                    : kl_name,
               {},
               {},
               {},
               "95 % CI"};
      for (const auto& [round, v] : *by) {
        const auto m = stat_of(v);
        c.x.push_back(stat_of(transitions_.at(round)).mean);
        c.y.push_back(m.mean);
        c.sd.push_back(m.ci95);
      }
      panel.series.push_back(c);
    }
  }

  // Team returns are in each setting's own reward (a latent-KL return is ~8x a class-KL one), so
  // the curves show them as a multiple of the setting's sweep on the evaluation episodes.
  void add_curves(std::vector<LinePanel>& curves) const {
    auto add = [&](LinePanel& panel, const std::map<int64_t, std::vector<double>>& by_round) {
      Series c{s_.name, {}, {}, {}};
      for (const auto& [round, v] : by_round) {
        const auto m = stat_of(v);
        c.x.push_back(static_cast<double>(round));
        c.y.push_back(m.mean);
        c.sd.push_back(m.sd);
      }
      panel.series.push_back(c);
    };
    auto ret = ret_;
    const bool scaled = base_.count("sweep") && base_.at("sweep").at("team_return") != 0;
    if (scaled)
      for (auto& [round, v] : ret)
        for (double& x : v) x /= base_.at("sweep").at("team_return");
    add(curves[0], ret);
    if (!scaled) curves[0].series.back().name += " (unscaled: no sweep baseline)";
    add(curves[1], acc_);
    add(curves[2], mia_);
  }

 private:
  const ExperimentSetting& s_;
  std::vector<std::string> runs_;  // "seed" or "vae/seed"
  std::map<std::string, std::vector<double>> values_;
  std::map<int64_t, std::vector<double>> ret_, acc_, mia_;
  std::map<std::string, std::map<std::string, double>> base_;
  // The probe's ICM reward and class information per evaluation round, each run's as a share of its first
  // evaluation's; the first's raw values; the transitions stored by each round.
  std::map<int64_t, std::vector<double>> probe_icm_, probe_used_, probe_kl_, transitions_;
  std::vector<double> probe_first_, probe_information_, last_icm_, last_used_, last_kl_;  // per run

  void add_probe(const std::string& metrics) {
    const auto icm = read_csv_column_by_row(metrics, "probe_icm_reward");
    if (icm.empty()) return;
    const auto kl = read_csv_column_by_row(metrics, "probe_class_information");
    const auto transitions = read_csv_column_by_row(metrics, "transitions");
    const double first_icm = icm.begin()->second, first_kl = kl.begin()->second;
    if (!(first_icm > 0) || !(first_kl > 0)) return;  // nothing to take a share of
    probe_first_.push_back(first_icm);
    probe_information_.push_back(first_kl);
    for (const auto& [round, v] : icm) {
      probe_icm_[round].push_back(v / first_icm);
      probe_kl_[round].push_back(kl.at(round) / first_kl);
      transitions_[round].push_back(transitions.at(round));
    }
    last_icm_.push_back(icm.rbegin()->second / first_icm);
    last_kl_.push_back(kl.rbegin()->second / first_kl);
    const auto used = read_csv_column_by_row(metrics, "probe_icm_reward_used");  // runs since the column exists
    if (used.empty() || !(used.begin()->second > 0)) return;
    for (const auto& [round, v] : used) probe_used_[round].push_back(v / used.begin()->second);
    last_used_.push_back(used.rbegin()->second / used.begin()->second);
  }
};

// The per-episode outcomes of one run's learnt team, named `name`.
PolicyEvaluation team_episodes(const fs::path& dir, const std::string& name, const Block& block = {}) {
  const auto file = dir / block.eval() / kEvaluationEpisodes;
  for (auto& e : read_evaluation_episodes(file.string()))
    if (e.policy == "dqn") {
      e.policy = name;
      return e;
    }
  throw Error(file.string() + ": holds no episodes of the learnt team (dqn)");
}

// The paired differences of the report: each setting's team against its baselines (runs: the
// team's evaluation with its M²VAE's baselines) and every setting against the reference (runs:
// both teams of one M²VAE and seed), pooled over the runs both have finished.
std::string paired_report(const ExperimentSpec& spec, const std::string& out, nlohmann::json& js,
                          const Block& block = {}) {
  std::string md;
  const auto done = [&](const fs::path& dir) { return fs::exists(run_evaluation(dir, block)); };
  for (const auto& s : spec.settings) {
    std::vector<std::vector<PolicyEvaluation>> runs;
    for (const auto& key : run_keys(spec)) {
      const auto dir = run_dir(spec, out, s, key);
      const auto base = baselines_dir(spec, out, s, key.vae, block) / kEvaluationEpisodes;
      if (!done(dir) || !fs::exists(base)) continue;
      runs.push_back({team_episodes(dir, s.name, block)});
      for (auto& b : read_evaluation_episodes(base.string())) runs.back().push_back(std::move(b));
    }
    if (runs.empty()) continue;
    const auto comparisons = pooled_comparisons(runs, s.name);
    js["baselines"][s.name] = paired_json(comparisons);
    md += fmt::format("{} runs:\n{}", runs.size(), paired_sentences(comparisons));
  }
  if (!md.empty()) md = "Each setting's learnt team against its baselines, paired on the same episodes:\n\n" + md;
  if (!spec.reference.empty()) {
    const auto& ref = named_setting(spec, spec.reference);
    std::string vs;
    for (const auto& s : spec.settings) {
      if (s.name == ref.name) continue;
      std::vector<std::vector<PolicyEvaluation>> runs;
      for (const auto& key : run_keys(spec)) {
        const auto dir = run_dir(spec, out, s, key), ref_dir = run_dir(spec, out, ref, key);
        if (done(dir) && done(ref_dir))
          runs.push_back({team_episodes(dir, s.name, block), team_episodes(ref_dir, ref.name, block)});
      }
      if (runs.empty()) continue;
      const auto comparisons = pooled_comparisons(runs, s.name);
      js["reference"][s.name] = paired_json(comparisons);
      vs += fmt::format("{} runs:\n{}", runs.size(), paired_sentences(comparisons));
    }
    if (!vs.empty())
      md += fmt::format(
          "\nEvery setting's learnt team against the reference `{}`, paired by M²VAE and seed on the same "
          "episodes (team returns of settings with another reward or travel cost are in different units):\n\n{}",
          ref.name, vs);
  }
  if (md.empty()) return md;
  return "\n## Paired differences (bootstrap 95 % intervals: runs resampled, then episodes within each run)\n\n" + md;
}

// What the embeddings hold (docs/design.md#curiosity): every finished run of a setting with an ICM on readings probed
// (probe_embeddings on its M²VAE's pretraining data; kept in the run's embedding_probe.json, so a report probes a run
// once), mean ± sd over runs per setting. summary.md's section and summary.json's entry.
std::string embeddings_report(const ExperimentSpec& spec, const std::string& out, nlohmann::json& js) {
  std::map<size_t, std::pair<data::Dataset, data::Dataset>> data;  // by M²VAE, loaded when first needed
  std::string rows;
  std::vector<std::string> modalities;
  for (const auto& s : spec.settings) {
    const auto curiosity = setting_config(s, spec.seeds[0]).curiosity;
    if (curiosity.input() != CuriosityInput::kReadings || !curiosity.icm()) continue;
    std::map<std::string, std::vector<double>> by;  // "icm <m>", "vae <m>", "icm all", "vae all", "vae fused"
    for (const auto& key : run_keys(spec)) {
      const auto dir = run_dir(spec, out, s, key);
      if (!finished(dir)) continue;
      const auto file = dir / "embedding_probe.json";
      if (!fs::exists(file)) {
        if (!data.count(key.vae)) {
          const auto vae = VaeCheckpoint::read(spec.vaes[key.vae]);
          Config c = Config::parse(vae.config_yaml(), vae.path() + " (its config)");
          data[key.vae] = load_pretrain_data(read_pretrain_config(c).data);
        }
        auto run = RLCheckpoint::read((dir / run_file_name(RunFile::kCheckpoint)).string())
                       .restore(setting_config(s, key.seed));
        auto icm = run.curiosity->module();
        const auto p = probe_embeddings(run.vae, icm, data.at(key.vae).first, data.at(key.vae).second);
        const nlohmann::json j{{"modalities", p.modalities}, {"icm", p.icm},         {"vae", p.vae},
                               {"icm_all", p.icm_all},       {"vae_all", p.vae_all}, {"vae_fused", p.vae_fused}};
        write_file_atomic(file.string(), j.dump(2) + "\n");
      }
      const auto j = read_json(file);
      modalities = j.at("modalities").get<std::vector<std::string>>();
      for (size_t m = 0; m < modalities.size(); ++m) {
        by["icm " + modalities[m]].push_back(j.at("icm").at(m).get<double>());
        by["vae " + modalities[m]].push_back(j.at("vae").at(m).get<double>());
      }
      for (const char* k : {"icm_all", "vae_all", "vae_fused"}) by[k].push_back(j.at(k).get<double>());
    }
    if (by.empty()) continue;
    const auto cell = [&](const std::string& k) {
      const auto m = stat_of(by.at(k));
      js[s.name][k] = stat_json(m);
      return fmt::format("{:.3f} ± {:.3f}", m.mean, m.sd);
    };
    for (const auto& m : modalities)
      rows += fmt::format("| {} | {} | {} | {} |\n", s.name, m, cell("icm " + m), cell("vae " + m));
    rows += fmt::format("| {} | all, side by side | {} | {} (fused μ: {}) |\n", s.name, cell("icm_all"),
                        cell("vae_all"), cell("vae_fused"));
    js[s.name]["runs"] = by.at("icm_all").size();
  }
  if (rows.empty()) return "";
  return "\n## What the embeddings hold: a naive-Bayes probe of an object's class (docs/design.md#curiosity)\n\n"
         "The same Gaussian naive Bayes fitted on the M²VAE's train split and scored on its test split, from the ICM's "
         "features φ of raw readings and from the M²VAE's means μ (mean ± sd over runs; in the default world one "
         "modality's reading is right at most half of the time):\n\n| setting | reading | ICM φ | M²VAE μ "
         "|\n|---|---|---|---|\n" +
         rows;
}

// Where the observations go (docs/design.md#distractor): per setting the learnt team's observations per PoI of each
// class (mean ± sd over runs), its paired difference to the reference's runs (same M²VAE and seed; bootstrap over
// runs), and the baselines' beside the reference (mean over the M²VAEs). Runs evaluated before the figure existed are
// left out. summary.md's section and summary.json's entry.
std::string observations_report(const ExperimentSpec& spec, const std::string& out, nlohmann::json& js) {
  const auto per_class = [](const nlohmann::json& p) {
    std::vector<double> v;
    if (!p.contains("observations_per_poi_by_class")) return v;
    for (const auto& x : p.at("observations_per_poi_by_class")) v.push_back(number(x));
    return v;
  };
  // By setting: per run (named as the fronts name them) the learnt team's figures.
  std::map<std::string, std::map<std::string, std::vector<double>>> runs;
  std::string rows;
  std::vector<std::string> names;
  size_t modalities = 0;  // of the first setting's world, whose class table sets the columns
  for (const auto& s : spec.settings) {
    const RLConfig config = setting_config(s, spec.seeds[0]);
    const auto& table = config.env.world().classes();
    if (names.empty()) {
      for (const auto& c : table.classes) names.push_back(c.name);
      modalities = config.env.world().robots().modalities().size();
    }
    if (static_cast<size_t>(table.size()) != names.size()) continue;  // another world's table: not one column set
    for (const auto& key : run_keys(spec)) {
      const auto file = run_evaluation(run_dir(spec, out, s, key));
      if (!fs::exists(file)) continue;
      const auto v = per_class(read_json(file).at("policies").at("dqn"));
      if (v.size() == names.size())
        runs[s.name][spec.vaes.size() == 1 ? fmt::format("{}", key.seed) : fmt::format("{}/{}", key.vae, key.seed)] = v;
    }
    if (!runs.count(s.name)) continue;
    auto& entry = js["settings"][s.name];
    std::string cells;
    for (size_t c = 0; c < names.size(); ++c) {
      std::vector<double> v;
      for (const auto& [run, figures] : runs.at(s.name)) v.push_back(figures[c]);
      const auto m = stat_of(v);
      entry[names[c]] = stat_json(m);
      cells += fmt::format(" {:.2f} ± {:.2f} |", m.mean, m.sd);
    }
    // Paired with the reference's run of the same M²VAE and seed, class by class.
    std::string vs;
    if (!spec.reference.empty() && s.name != spec.reference && runs.count(spec.reference)) {
      const auto& ref = runs.at(spec.reference);
      for (size_t c = 0; c < names.size(); ++c) {
        std::vector<double> a, b;
        for (const auto& [run, figures] : runs.at(s.name))
          if (ref.count(run)) a.push_back(figures[c]), b.push_back(ref.at(run)[c]);
        if (a.empty()) continue;
        const auto d = paired_bootstrap(a, b);
        entry["minus_reference"][names[c]] = {{"mean", d.mean}, {"low", d.low}, {"high", d.high}, {"pairs", d.pairs}};
        vs += fmt::format("{}{:+.2f} [{:+.2f}, {:+.2f}]{}", vs.empty() ? "" : "; ", d.mean, d.low, d.high,
                          d.shown() ? "" : " (not shown)");
      }
    }
    rows += fmt::format("| {} | dqn |{} {} | {} |\n", s.name, cells, runs.at(s.name).size(), vs.empty() ? "" : vs);
    // The baselines beside the reference (or the first setting), averaged over the M²VAEs evaluated.
    if (s.name != (spec.reference.empty() ? spec.settings.front().name : spec.reference)) continue;
    std::map<std::string, std::vector<std::vector<double>>> base;
    for (size_t j = 0; j < spec.vaes.size(); ++j) {
      const auto file = baselines_dir(spec, out, s, j) / kEvaluationJson;
      if (!fs::exists(file)) continue;
      const auto evaluation = read_json(file);  // held: the loop runs over a part of it
      for (const auto& [name, p] : evaluation.at("policies").items()) {
        const auto v = per_class(p);
        if (v.size() == names.size()) base[name].push_back(v);
      }
    }
    for (const auto& [name, by_vae] : base) {
      std::string bcells;
      for (size_t c = 0; c < names.size(); ++c) {
        double sum = 0;
        for (const auto& v : by_vae) sum += v[c];
        entry["baselines"][name][names[c]] = sum / static_cast<double>(by_vae.size());
        bcells += fmt::format(" {:.2f} |", sum / static_cast<double>(by_vae.size()));
      }
      rows += fmt::format("| {} | {} |{} {} M²VAE{} | |\n", s.name, name, bcells, by_vae.size(),
                          by_vae.size() == 1 ? "" : "s");
    }
  }
  if (rows.empty()) return "";
  js["classes"] = names;
  std::string head = "| setting | policy |", rule = "|---|---|";
  for (const auto& n : names) head += fmt::format(" {} |", n), rule += "---|";
  return fmt::format(
      "\n## Where the observations go: observations per PoI of each class (docs/design.md#distractor)\n\nEach "
      "modality observes a PoI at most once (at most {} per PoI); the learnt team's mean ± sd over runs{}, and the "
      "baselines beside `{}`, mean over the M²VAEs.\n\n{} runs | − reference |\n{}---|---|\n{}",
      modalities,
      spec.reference.empty() ? std::string()
                             : fmt::format(", its paired difference to `{}` class by class (bootstrap 95 % intervals "
                                           "over runs of the same M²VAE and seed)",
                                           spec.reference),
      spec.reference.empty() ? spec.settings.front().name : spec.reference, head, rule, rows);
}

// The fronts of docs/design.md#fronts: per M²VAE the range (clairvoyant's and tour's paths) and the stop baseline's
// point, from the first front's first setting's baselines; per front each run's area (every setting of it finished
// with that M²VAE and seed), paired with the reference front's; the baselines' fronts over the reference front's
// settings (a baseline that acts on λ_d moves along them, the others repeat one point). summary.md's section,
// summary.json's entry, fronts.png's lines.
std::string fronts_report(const ExperimentSpec& spec, const std::string& out, nlohmann::json& js) {
  if (spec.fronts.empty()) return "";
  const auto setting = [&](const std::string& name) -> const ExperimentSetting& { return named_setting(spec, name); };
  const auto point = [](const nlohmann::json& p) {
    return FrontPoint{number(p.at("path_length").at("mean")), number(p.at("accuracy").at("mean"))};
  };
  auto ref_front = std::find_if(spec.fronts.begin(), spec.fronts.end(), [&](const ExperimentFront& f) {
    return std::find(f.settings.begin(), f.settings.end(), spec.reference) != f.settings.end();
  });
  const auto& along = ref_front == spec.fronts.end() ? spec.fronts.front() : *ref_front;
  struct Range {
    FrontPoint stop;
    double low = 0, high = 0;
  };
  std::map<size_t, Range> range;  // by M²VAE
  for (size_t j = 0; j < spec.vaes.size(); ++j) {
    const auto file = baselines_dir(spec, out, setting(spec.fronts.front().settings.front()), j) / kEvaluationJson;
    if (!fs::exists(file)) continue;
    const auto p = read_json(file).at("policies");
    if (!p.contains("stop") || !p.contains("clairvoyant") || !p.contains("tour"))
      throw Error(
          fmt::format("{}: the fronts need the baselines stop, clairvoyant and tour in it (an evaluation from "
                      "before they were listed: remove the folder and run the experiment again)",
                      file.string()));
    range[j] = {point(p.at("stop")), point(p.at("clairvoyant")).path, point(p.at("tour")).path};
  }
  if (range.empty()) return "";
  const auto key_name = [&](const RunKey& k) {
    return spec.vaes.size() == 1 ? fmt::format("{}", k.seed) : fmt::format("{}/{}", k.vae, k.seed);
  };
  // Each front's area per run, and its mean points for the plot.
  std::map<std::string, std::map<std::string, double>> areas;
  std::vector<Series> lines;
  for (const auto& f : spec.fronts) {
    Series line{f.name, {}, {}};
    std::map<std::string, std::vector<double>> paths, accuracies;
    for (const auto& key : run_keys(spec)) {
      if (!range.count(key.vae)) continue;
      std::vector<FrontPoint> points{range.at(key.vae).stop};
      for (const auto& name : f.settings) {
        const auto file = run_evaluation(run_dir(spec, out, setting(name), key));
        if (!fs::exists(file)) break;
        points.push_back(point(read_json(file).at("policies").at("dqn")));
        paths[name].push_back(points.back().path);
        accuracies[name].push_back(points.back().accuracy);
      }
      if (points.size() != f.settings.size() + 1) continue;
      areas[f.name][key_name(key)] = front_area(points, range.at(key.vae).low, range.at(key.vae).high);
    }
    for (const auto& name : f.settings)
      if (paths.count(name)) {
        line.x.push_back(stat_of(paths.at(name)).mean);
        line.y.push_back(stat_of(accuracies.at(name)).mean);
      }
    lines.push_back(line);
  }
  // The baselines' areas per M²VAE, and each run's of the reference front against its M²VAE's.
  std::map<std::string, std::map<size_t, double>> base_areas;
  std::map<std::string, nlohmann::json> baselines_read;  // each baselines file read once, by path
  const auto baselines_of = [&](const fs::path& file) -> const nlohmann::json& {
    auto it = baselines_read.find(file.string());
    if (it == baselines_read.end()) it = baselines_read.emplace(file.string(), read_json(file).at("policies")).first;
    return it->second;
  };
  for (const auto& b : spec.baselines) {
    if (b == "stop") continue;
    Series line{b + " (baseline)", {}, {}};
    std::map<std::string, std::vector<FrontPoint>> by_setting;
    for (const auto& [j, r] : range) {
      std::vector<FrontPoint> points{r.stop};
      for (const auto& name : along.settings) {
        const auto file = baselines_dir(spec, out, setting(name), j) / kEvaluationJson;
        if (!fs::exists(file)) break;
        const auto& policies = baselines_of(file);
        if (!policies.contains(b)) break;  // a baselines folder from before `b` was listed
        points.push_back(point(policies.at(b)));
        by_setting[name].push_back(points.back());
      }
      if (points.size() == along.settings.size() + 1) base_areas[b][j] = front_area(points, r.low, r.high);
    }
    for (const auto& name : along.settings)
      if (by_setting.count(name)) {
        std::vector<double> x, y;
        for (const auto& p : by_setting.at(name)) x.push_back(p.path), y.push_back(p.accuracy);
        line.x.push_back(stat_of(x).mean);
        line.y.push_back(stat_of(y).mean);
      }
    lines.push_back(line);
  }
  std::vector<double> lows, highs;
  for (const auto& [j, r] : range) lows.push_back(r.low), highs.push_back(r.high);
  std::string md = fmt::format(
      "\n## Accuracy-path fronts (docs/design.md#fronts)\n\nThe mean accuracy over path budgets from `clairvoyant`'s "
      "path ({:.1f} m) to `tour`'s ({:.1f} m) that each team's settings attain, mixed, with `stop`'s point ({:.3f} "
      "at 0 m) as the floor; per run (every setting of the front with the same M²VAE and seed), and for a baseline "
      "per M²VAE over the settings of `{}`. Differences are paired by run (bootstrap 95 % intervals over runs).\n\n"
      "| front | settings | area | runs | − `{}` |\n|---|---|---|---|---|\n",
      stat_of(lows).mean, stat_of(highs).mean, range.begin()->second.stop.accuracy, along.name, along.name);
  const auto& ref_areas = areas[along.name];
  const auto paired = [&](const std::function<double(const std::string&, double)>& other, nlohmann::json& at) {
    std::vector<double> a, b;
    for (const auto& [run, area] : ref_areas) {
      const double o = other(run, area);
      if (std::isnan(o)) continue;
      a.push_back(o), b.push_back(area);
    }
    if (a.empty()) return std::string("–");
    const auto d = paired_bootstrap(a, b);
    at = {{"mean", d.mean}, {"low", d.low}, {"high", d.high}, {"pairs", d.pairs}};
    return fmt::format("{:+.4f} [{:+.4f}, {:+.4f}]{}", d.mean, d.low, d.high, d.shown() ? "" : " (not shown)");
  };
  for (const auto& f : spec.fronts) {
    auto& entry = js[f.name];
    entry["settings"] = f.settings;
    const auto& by_run = areas[f.name];
    std::vector<double> v;
    for (const auto& [run, area] : by_run) entry["per_run"][run] = area, v.push_back(area);
    if (v.empty()) continue;
    const auto m = stat_of(v);
    entry["area"] = stat_json(m);
    std::string vs = "";
    if (f.name != along.name)
      vs = paired([&](const std::string& run, double) { return by_run.count(run) ? by_run.at(run) : std::nan(""); },
                  entry["minus_reference"]);
    md += fmt::format("| {} | {} | {:.4f} ± {:.4f} | {} | {} |\n", f.name, fmt::join(f.settings, ", "), m.mean, m.sd,
                      v.size(), vs);
  }
  for (const auto& base : base_areas) {
    const auto& b = base.first;
    const auto& by_vae = base.second;  // a plain reference: C++17 lambdas cannot capture a structured binding
    auto& entry = js["baselines"][b];
    std::vector<double> v;
    for (const auto& [j, area] : by_vae) entry["per_vae"][fmt::format("{}", j)] = area, v.push_back(area);
    // The baseline's area of the run's M²VAE against the reference front's run.
    const auto vs = paired(
        [&](const std::string& run, double) {
          const auto j = spec.vaes.size() == 1 ? size_t{0} : std::stoul(run.substr(0, run.find('/')));
          return by_vae.count(j) ? by_vae.at(j) : std::nan("");
        },
        entry["minus_reference"]);
    md += fmt::format("| {} (baseline) | {} | {:.4f} | {} M²VAE{} | {} |\n", b, fmt::join(along.settings, ", "),
                      stat_of(v).mean, v.size(), v.size() == 1 ? "" : "s", vs);
  }
  LinePanel panel{"each front's settings (mean over runs) and the baselines'", "PoI accuracy", lines};
  panel.point_labels = true;
  plot_line_panels({panel}, "accuracy-path fronts", "path length (m)", (fs::path(out) / "fronts.png").string(), 900,
                   560, 1);
  return md;
}

// curves.png and pareto.png: the whole accuracy-travel plane, and its top (where the accurate
// policies crowd) with the same x axis.
void plot_experiment(const std::vector<LinePanel>& curves, const std::vector<Series>& pareto, const std::string& out) {
  plot_line_panels(curves, "learnt teams: greedy evaluation during training (mean +/- sd over seeds)", "round",
                   (fs::path(out) / "curves.png").string(), 520, 420);
  LinePanel plane{"every setting's learnt team (mean over seeds) and the baselines", "PoI accuracy", pareto};
  plane.point_labels = true;
  LinePanel top{"the same, accuracy above 0.93", "PoI accuracy", {}, 0.93, 1.0};
  top.point_labels = true;
  for (const auto& p : pareto)
    if (p.y[0] >= 0.93) top.series.push_back(p);
  plot_line_panels({plane, top}, "accuracy against travel", "path length (m)", (fs::path(out) / "pareto.png").string(),
                   900, 520, 1);
}

// The evaluations' overrides that put them on the spec's block of episodes (and a transfer block's world).
std::vector<std::string> split_sets(const ExperimentSpec& spec, const Block& block = {}) {
  std::vector<std::string> sets = block.sets;
  sets.push_back(fmt::format("evaluate.seed={}", first_seed(spec.split)));
  return sets;
}

std::vector<Block> transfer_blocks(const ExperimentSpec& spec) {
  std::vector<Block> blocks;
  for (const auto& t : spec.transfers) blocks.push_back({t.name, t.sets});
  return blocks;
}

// The table's head of summary.md.
std::string table_head(const ExperimentSpec& spec) {
  return fmt::format(
      "| setting | policy | PoI accuracy | path length (m) | excess travel | observations | team return | "
      "most-informative: gain | reward | estimator agreement (lowest) | runs ({}seed) |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|\n",
      spec.vaes.size() == 1 ? "" : "M²VAE/");
}

}  // namespace

ExperimentSpec read_experiment(const std::string& path) {
  ExperimentSpec spec;
  spec.source = path;
  Config c = Config::load(path);
  const auto vae = c.get_string("vae", "");
  spec.vaes = c.get_string_list("vaes", {});
  if (!vae.empty() && !spec.vaes.empty())
    throw Error(path + ": keys 'vae' and 'vaes': give one M2VAE checkpoint (vae) or a list (vaes), not both");
  if (!vae.empty()) spec.vaes = {vae};
  spec.seeds = c.get_int_list("seeds", {}, std::numeric_limits<int64_t>::min());
  spec.episodes = c.get_int("episodes", spec.episodes, 1);
  spec.split = parse_enum<EvaluationSplit>(c.get_string("split", "validation"), path + ": key 'split'");
  spec.baselines = c.get_string_list("baselines", {});
  spec.reference = c.get_string("reference", "");
  const auto names = c.map_keys("settings");
  for (const auto& name : names) {
    check_setting_name(name, fmt::format("{}: setting '{}'", path, name));
    ExperimentSetting s;
    s.name = name;
    s.config = c.get_string("settings." + name + ".config", "");
    s.sets = c.get_string_list("settings." + name + ".set", {});
    s.state_icm_from = c.get_string("settings." + name + ".state_icm_from", "");
    spec.settings.push_back(s);
  }
  for (const auto& name : c.map_keys("transfer")) {
    check_setting_name(name, fmt::format("{}: transfer block '{}'", path, name));
    TransferBlock t{name, c.get_string_list("transfer." + name, {})};
    if (t.sets.empty())
      throw Error(fmt::format("{}: transfer block '{}': give its overrides, [key=value, ...]", path, name));
    spec.transfers.push_back(t);
  }
  for (const auto& name : c.map_keys("fronts")) {
    check_setting_name(name, fmt::format("{}: front '{}'", path, name));
    ExperimentFront f{name, c.get_string_list("fronts." + name, {})};
    if (f.settings.empty())
      throw Error(fmt::format("{}: front '{}': give its settings, [setting, ...] (one per travel cost)", path, name));
    spec.fronts.push_back(f);
  }
  c.check_no_unknown_keys();  // a typo (`vea:`) is named as such before a key is missed
  if (spec.vaes.empty())
    throw Error(path + ": key 'vae' (or 'vaes'): the M2VAE checkpoint every run trains on is missing");
  for (const auto& v : spec.vaes)
    if (std::count(spec.vaes.begin(), spec.vaes.end(), v) > 1)
      throw Error(fmt::format("{}: key 'vaes': '{}' is listed twice", path, v));
  if (spec.seeds.empty()) throw Error(path + ": key 'seeds': give at least one seed");
  for (int64_t s : spec.seeds)
    if (s < 0) throw Error(fmt::format("{}: key 'seeds': {} is negative", path, s));
  for (const auto& b : spec.baselines) {
    const auto& names = agents::policy_names();
    if (b == "dqn" || std::find(names.begin(), names.end(), b) == names.end())
      throw Error(
          fmt::format("{}: key 'baselines': '{}' is not a baseline (one of {})", path, b, agents::policy_names_text()));
  }
  if (spec.settings.empty())
    throw Error(path + ": key 'settings': a map of name: {config: FILE, set: [key=value, ...]}");
  if (!spec.reference.empty() && std::none_of(spec.settings.begin(), spec.settings.end(),
                                              [&](const ExperimentSetting& s) { return s.name == spec.reference; }))
    throw Error(fmt::format("{}: key 'reference': '{}' is not one of the settings", path, spec.reference));
  for (const auto& f : spec.fronts)
    for (const auto& name : f.settings)
      if (std::none_of(spec.settings.begin(), spec.settings.end(),
                       [&](const ExperimentSetting& s) { return s.name == name; }))
        throw Error(fmt::format("{}: front '{}': '{}' is not one of the settings", path, f.name, name));
  if (!spec.fronts.empty())
    for (const char* b : {"stop", "clairvoyant", "tour"})
      if (std::find(spec.baselines.begin(), spec.baselines.end(), b) == spec.baselines.end())
        throw Error(
            fmt::format("{}: key 'fronts': needs the baseline '{}' in 'baselines' (a front is scored from "
                        "stop's point between clairvoyant's and tour's paths)",
                        path, b));
  for (const auto& s : spec.settings) {
    const auto where = fmt::format("{}: setting '{}'", path, s.name);
    if (s.config.empty() || !fs::exists(s.config))
      throw Error(fmt::format("{}: config '{}' does not exist", where, s.config));
  }
  // Every setting reads (unknown keys, ranges) before anything runs, and with every transfer block's overrides, which
  // are those `m2as evaluate --set` takes.
  for (const auto& t : spec.transfers)
    for (const auto& set : t.sets)
      if (set.rfind("world.", 0) != 0 && set.rfind("env.", 0) != 0 && set.rfind("evaluate.", 0) != 0)
        throw Error(
            fmt::format("{}: transfer block '{}': '{}': an evaluation overrides world.*, env.* or evaluate.* keys",
                        path, t.name, set));
  for (size_t i = 0; i < spec.settings.size(); ++i) {
    const auto& s = spec.settings[i];
    if (s.state_icm_from.empty()) continue;
    const auto from = std::find_if(spec.settings.begin(), spec.settings.begin() + static_cast<std::ptrdiff_t>(i),
                                   [&](const ExperimentSetting& o) { return o.name == s.state_icm_from; });
    const auto where = fmt::format("{}: setting '{}': key 'state_icm_from'", path, s.name);
    if (from == spec.settings.begin() + static_cast<std::ptrdiff_t>(i))
      throw Error(
          fmt::format("{}: '{}' is not a setting listed before it (its runs train first)", where, s.state_icm_from));
    const auto source = setting_config(*from, spec.seeds[0]);
    if (!source.curiosity.icm() || source.curiosity.input() != CuriosityInput::kReadings)
      throw Error(fmt::format("{}: '{}' trains no ICM on raw readings (curiosity.icm, curiosity.input readings)", where,
                              s.state_icm_from));
  }
  for (const auto& s : spec.settings) {
    try {
      setting_config(with_state_icm(spec, s, s.state_icm_from), spec.seeds[0]);
      for (const auto& t : spec.transfers) {
        auto with = s;
        with.sets.insert(with.sets.end(), t.sets.begin(), t.sets.end());
        try {
          setting_config(with, spec.seeds[0]);
        } catch (const Error& e) {
          throw Error(fmt::format("transfer block '{}': {}", t.name, e.what()));
        }
      }
    } catch (const Error& e) {
      throw Error(fmt::format("{}: setting '{}': {}", path, s.name, e.what()));
    }
  }
  return spec;
}

void run_experiment(const ExperimentSpec& spec, const std::string& out) {
  const auto t0 = std::chrono::steady_clock::now();
  const auto keys = run_keys(spec);
  const size_t total = spec.settings.size() * keys.size();
  size_t done = 0, trained = 0;
  double trained_seconds = 0;
  for (const auto& s : spec.settings) {
    for (const auto& key : keys) {
      const auto dir = run_dir(spec, out, s, key);
      const auto cfg = setting_config(with_state_icm(spec, s, source_checkpoint(spec, out, s, key)), key.seed);
      check_same_config(dir, cfg);
      ++done;
      const auto what = spec.vaes.size() == 1 ? fmt::format("{} seed {}", s.name, key.seed)
                                              : fmt::format("{} vae {} seed {}", s.name, key.vae, key.seed);
      if (finished(dir)) {
        fmt::print(stderr, "experiment: run {}/{}: {} finished before, skipped\n", done, total, what);
        continue;
      }
      const size_t left = total - done + 1;
      fmt::print(stderr, "experiment: run {}/{}: {} (elapsed {:.0f} s{})\n", done, total, what, seconds_since(t0),
                 trained > 0 ? fmt::format(", about {:.0f} s left", trained_seconds / trained * left) : "");
      const auto start = std::chrono::steady_clock::now();
      // A run killed before its first checkpoint starts over (--force); one with a checkpoint resumes.
      const auto checkpoint = dir / run_file_name(RunFile::kCheckpoint);
      const bool resume = fs::exists(checkpoint);
      run_train(cfg, spec.vaes[key.vae], dir.string(), RunFolderOptions().resume(resume).force(!resume));
      run_evaluate(checkpoint.string(), {"dqn"}, spec.episodes, (dir / "eval").string(), "", split_sets(spec));
      trained_seconds += seconds_since(start);
      ++trained;
    }
    for (size_t j = 0; j < spec.vaes.size(); ++j) {
      const auto baselines = baselines_dir(spec, out, s, j);
      if (spec.baselines.empty() || fs::exists(baselines / kEvaluationJson)) continue;
      fmt::print(stderr, "experiment: {}: the baselines on the runs' episodes{}\n", s.name,
                 spec.vaes.size() == 1 ? "" : fmt::format(" (vae {})", j));
      run_evaluate((run_dir(spec, out, s, {j, spec.seeds[0]}) / run_file_name(RunFile::kCheckpoint)).string(),
                   spec.baselines, spec.episodes, baselines.string(), "", split_sets(spec));
    }
  }
  // Zero-shot: every finished run and the baselines again on each transfer block's episodes.
  for (const auto& block : transfer_blocks(spec))
    for (const auto& s : spec.settings) {
      for (const auto& key : keys) {
        const auto dir = run_dir(spec, out, s, key);
        if (!finished(dir) || fs::exists(run_evaluation(dir, block))) continue;
        fmt::print(stderr, "experiment: transfer {}: {} vae {} seed {}\n", block.name, s.name, key.vae, key.seed);
        run_evaluate((dir / run_file_name(RunFile::kCheckpoint)).string(), {"dqn"}, spec.episodes,
                     (dir / block.eval()).string(), "", split_sets(spec, block));
      }
      for (size_t j = 0; j < spec.vaes.size(); ++j) {
        const auto baselines = baselines_dir(spec, out, s, j, block);
        const auto first = run_dir(spec, out, s, {j, spec.seeds[0]});
        if (spec.baselines.empty() || !finished(first) || fs::exists(baselines / kEvaluationJson)) continue;
        fmt::print(stderr, "experiment: transfer {}: {}: the baselines (vae {})\n", block.name, s.name, j);
        run_evaluate((first / run_file_name(RunFile::kCheckpoint)).string(), spec.baselines, spec.episodes,
                     baselines.string(), "", split_sets(spec, block));
      }
    }
  fmt::print("{}", write_experiment_report(spec, out));
}

std::string write_experiment_report(const ExperimentSpec& spec, const std::string& out) {
  make_folder(out);  // --report-only before any run has finished
  nlohmann::json summary;
  summary["experiment"] = spec.source;
  summary["vaes"] = spec.vaes;
  summary["seeds"] = spec.seeds;
  summary["episodes"] = spec.episodes;
  summary["split"] = enum_name(spec.split);
  std::string md = fmt::format(
      "Experiment {} into {}: {} settings × {} M²VAE{} × {} seeds, {} evaluation episodes per run ({} block, seeds "
      "from {}). The learnt team's figures are mean ± sd over the runs; team returns and most-informative actions "
      "are in each setting's own reward; the baselines (one evaluation per setting and M²VAE, on the same episodes, "
      "averaged over the M²VAEs) do not depend on the training seed.\n\n{}",
      spec.source, out, spec.settings.size(), spec.vaes.size(), spec.vaes.size() == 1 ? "" : "s", spec.seeds.size(),
      spec.episodes, enum_name(spec.split), first_seed(spec.split), table_head(spec));
  std::vector<LinePanel> curves{{"", "team return / sweep's", {}},
                                {"", "PoI accuracy", {}, 0.0, 1.0},
                                {"", "most-informative actions (gain)", {}, 0.0, 1.0}};
  std::vector<Series> pareto;
  std::set<std::string> baseline_points;
  LinePanel boredom_panel{"", "reward on the probe of first observations / at the first evaluation", {}};
  std::string boredom;
  for (const auto& s : spec.settings) {
    const SettingReport report(spec, s, out);
    if (report.empty()) continue;
    md += report.rows(summary["settings"][s.name]);
    report.add_points(pareto, baseline_points);
    report.add_curves(curves);
    if (report.has_probe()) boredom += report.boredom(summary["boredom"][s.name]);
    report.add_boredom(boredom_panel);
  }
  if (!boredom.empty()) {
    md +=
        "\n## Boredom: the curiosity module's reward on a fixed probe of first observations (docs/design.md#curiosity)"
        "\n\n" +
        boredom;
    plot_line_panels({boredom_panel}, "boredom: the ICM's reward and the KL's on the same first observations",
                     "transitions stored", (fs::path(out) / "boredom.png").string(), 720, 460);
  }
  md += paired_report(spec, out, summary["paired"]);
  md += fronts_report(spec, out, summary["fronts"]);
  md += embeddings_report(spec, out, summary["embeddings"]);
  md += observations_report(spec, out, summary["observations"]);
  for (const auto& block : transfer_blocks(spec)) {
    auto& js = summary["transfer"][block.name];
    js["set"] = block.sets;
    std::string rows;
    for (const auto& s : spec.settings) {
      const SettingReport report(spec, s, out, block);
      if (!report.empty()) rows += report.rows(js["settings"][s.name]);
    }
    if (rows.empty()) continue;
    md += fmt::format("\n## Transfer block `{}`: the same teams, not retrained, with --set {} ({} block)\n\n{}{}",
                      block.name, fmt::join(block.sets, " "), enum_name(spec.split), table_head(spec), rows);
    md += paired_report(spec, out, js["paired"], block);
  }
  write_file_atomic((fs::path(out) / "summary.json").string(), summary.dump(2) + "\n");
  write_file_atomic((fs::path(out) / "summary.md").string(), md);
  plot_experiment(curves, pareto, out);
  return md;
}

}  // namespace m2as::trainers
