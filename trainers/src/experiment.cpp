// `m2as experiment`: settings × seeds trained, evaluated and summarised over seeds.
#include "m2as/trainers/experiment.h"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "m2as/agents/policy_registry.h"
#include "m2as/core/atomic_file.h"
#include "m2as/core/error.h"
#include "m2as/trainers/config.h"
#include "m2as/trainers/evaluate.h"
#include "m2as/trainers/plot.h"
#include "m2as/trainers/policy_evaluation.h"
#include "m2as/trainers/rl_checkpoint.h"
#include "m2as/trainers/rl_config.h"
#include "m2as/trainers/train.h"

namespace fs = std::filesystem;

namespace m2as::trainers {
namespace {

std::vector<std::string> strings(const YAML::Node& n, const std::string& where) {
  std::vector<std::string> out;
  if (!n) return out;
  if (!n.IsSequence()) throw Error(where + ": must be a list");
  for (const auto& item : n) out.push_back(item.as<std::string>());
  return out;
}

// The run's configuration as `m2as train --config C --set … --seed s` would read it.
RLConfig setting_config(const ExperimentSetting& s, int64_t seed) {
  Config c = Config::load(s.config, s.sets);
  c.apply_override(fmt::format("seed={}", seed));
  return read_rl_config(c);
}

fs::path run_dir(const std::string& out, const ExperimentSetting& s, int64_t seed) {
  return fs::path(out) / s.name / fmt::format("seed-{}", seed);
}

bool finished(const fs::path& dir) { return fs::exists(dir / "eval" / "evaluation.json"); }

// A folder that already holds a run must hold this configuration's. The stored configuration is
// read again by this version, so that a run made before an option existed (its default filled in
// now) counts as the same.
void check_same_config(const fs::path& dir, const RLConfig& cfg) {
  const auto ckpt = dir / "checkpoint.pt";
  if (!fs::exists(ckpt)) return;
  Config stored = Config::parse(RLCheckpoint::read(ckpt.string()).config_yaml(), ckpt.string());
  if (read_rl_config(stored).resolved_yaml != cfg.resolved_yaml)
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

// Column `name` of a metrics.csv by round (NaN for empty cells).
std::map<int64_t, double> csv_column(const fs::path& path, const std::string& name) {
  std::ifstream in(path);
  std::map<int64_t, double> out;
  std::string line, cell;
  if (!std::getline(in, line)) return out;
  std::vector<std::string> names;
  for (std::istringstream head(line); std::getline(head, cell, ',');) names.push_back(cell);
  const auto col = std::find(names.begin(), names.end(), name) - names.begin();
  if (col == static_cast<long>(names.size()) || names.empty() || names[0] != "round") return out;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    for (std::istringstream row(line); std::getline(row, cell, ',');) cells.push_back(cell);
    if (cells.size() <= static_cast<size_t>(col) || cells[col].empty()) continue;
    out[std::stoll(cells[0])] = std::stod(cells[col]);
  }
  return out;
}

}  // namespace

ExperimentSpec read_experiment(const std::string& path) {
  ExperimentSpec spec;
  spec.source = path;
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw Error(path + ": cannot be read");
  } catch (const YAML::Exception& e) {
    throw Error(fmt::format("{}: not valid YAML: {}", path, e.what()));
  }
  if (!root.IsMap()) throw Error(path + ": must be a map of vae, seeds, episodes, baselines, settings");
  const std::set<std::string> known{"vae", "seeds", "episodes", "baselines", "settings"};
  for (const auto& kv : root)
    if (!known.count(kv.first.as<std::string>()))
      throw Error(fmt::format("{}: unknown key '{}' (known: vae, seeds, episodes, baselines, settings)", path,
                              kv.first.as<std::string>()));
  try {
    spec.vae = root["vae"].as<std::string>("");
    if (spec.vae.empty()) throw Error(path + ": key 'vae': the M2VAE checkpoint every run trains on is missing");
    for (const auto& s : root["seeds"]) spec.seeds.push_back(s.as<int64_t>());
    if (spec.seeds.empty()) throw Error(path + ": key 'seeds': give at least one seed");
    for (int64_t s : spec.seeds)
      if (s < 0) throw Error(fmt::format("{}: key 'seeds': {} is negative", path, s));
    spec.episodes = root["episodes"].as<int64_t>(200);
    if (spec.episodes < 1) throw Error(path + ": key 'episodes': must be positive");
    spec.baselines = strings(root["baselines"], path + ": key 'baselines'");
    for (const auto& b : spec.baselines) {
      const auto& names = agents::policy_names();
      if (b == "dqn" || std::find(names.begin(), names.end(), b) == names.end())
        throw Error(fmt::format("{}: key 'baselines': '{}' is not a baseline (one of {})", path, b,
                                agents::policy_names_text()));
    }
    const auto settings = root["settings"];
    if (!settings || !settings.IsMap() || settings.size() == 0)
      throw Error(path + ": key 'settings': a map of name: {config: FILE, set: [key=value, ...]}");
    for (const auto& kv : settings) {
      ExperimentSetting s;
      s.name = kv.first.as<std::string>();
      const auto where = fmt::format("{}: setting '{}'", path, s.name);
      if (s.name.empty() || s.name == "." || s.name == ".." ||
          s.name.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_.-") !=
              std::string::npos)
        throw Error(where + ": a name is a folder name of letters, digits, '_', '.' and '-'");
      if (!kv.second.IsMap()) throw Error(where + ": must be {config: FILE, set: [...]}");
      for (const auto& field : kv.second)
        if (field.first.as<std::string>() != "config" && field.first.as<std::string>() != "set")
          throw Error(fmt::format("{}: unknown key '{}' (config, set)", where, field.first.as<std::string>()));
      s.config = kv.second["config"].as<std::string>("");
      if (s.config.empty() || !fs::exists(s.config))
        throw Error(fmt::format("{}: config '{}' does not exist", where, s.config));
      s.sets = strings(kv.second["set"], where + ": key 'set'");
      spec.settings.push_back(s);
    }
  } catch (const YAML::Exception& e) {
    throw Error(fmt::format("{}: {}", path, e.what()));
  }
  // Every setting reads (unknown keys, ranges) before anything runs.
  for (const auto& s : spec.settings) {
    try {
      setting_config(s, spec.seeds[0]);
    } catch (const Error& e) {
      throw Error(fmt::format("{}: setting '{}': {}", path, s.name, e.what()));
    }
  }
  return spec;
}

void run_experiment(const ExperimentSpec& spec, const std::string& out) {
  const auto t0 = std::chrono::steady_clock::now();
  const size_t total = spec.settings.size() * spec.seeds.size();
  size_t done = 0, trained = 0;
  double trained_seconds = 0;
  for (const auto& s : spec.settings) {
    for (int64_t seed : spec.seeds) {
      const auto dir = run_dir(out, s, seed);
      const auto cfg = setting_config(s, seed);
      check_same_config(dir, cfg);
      ++done;
      if (finished(dir)) {
        fmt::print(stderr, "experiment: run {}/{}: {} seed {} finished before, skipped\n", done, total, s.name, seed);
        continue;
      }
      const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const size_t left = total - done + 1;
      fmt::print(stderr, "experiment: run {}/{}: {} seed {} (elapsed {:.0f} s{})\n", done, total, s.name, seed, elapsed,
                 trained > 0 ? fmt::format(", about {:.0f} s left", trained_seconds / trained * left) : "");
      const auto start = std::chrono::steady_clock::now();
      // A run killed before its first checkpoint starts over (--force); one with a checkpoint resumes.
      const bool resume = fs::exists(dir / "checkpoint.pt");
      run_train(cfg, spec.vae, dir.string(), RunFolderOptions().resume(resume).force(!resume));
      run_evaluate((dir / "checkpoint.pt").string(), {"dqn"}, spec.episodes, (dir / "eval").string());
      trained_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      ++trained;
    }
    const auto baselines = fs::path(out) / s.name / "baselines";
    if (!spec.baselines.empty() && !fs::exists(baselines / "evaluation.json")) {
      fmt::print(stderr, "experiment: {}: the baselines on the runs' episodes\n", s.name);
      run_evaluate((run_dir(out, s, spec.seeds[0]) / "checkpoint.pt").string(), spec.baselines, spec.episodes,
                   baselines.string());
    }
  }
  fmt::print("{}", write_experiment_report(spec, out));
}

std::string write_experiment_report(const ExperimentSpec& spec, const std::string& out) {
  std::error_code ec;
  fs::create_directories(out, ec);  // --report-only before any run has finished
  if (!fs::is_directory(out, ec)) throw Error(fmt::format("{}: cannot create the experiment folder", out));
  nlohmann::json summary;
  summary["experiment"] = spec.source;
  summary["seeds"] = spec.seeds;
  summary["episodes"] = spec.episodes;
  std::string md = fmt::format(
      "Experiment {} into {}: {} settings × {} seeds, {} evaluation episodes per run. The learnt team's figures are "
      "mean ± sd over the seeds; team returns and most-informative actions are in each setting's own reward; the "
      "baselines (one evaluation per setting, on the same episodes) do not depend on the training seed.\n\n"
      "| setting | policy | PoI accuracy | path length (m) | excess travel | observations | team return | "
      "most-informative: gain | reward | estimator agreement (lowest) | seeds |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|\n",
      spec.source, out, spec.settings.size(), spec.seeds.size(), spec.episodes);
  // Team returns are in each setting's own reward (a latent-KL return is ~8x a class-KL one), so
  // the curves show them as a multiple of the setting's sweep on the evaluation episodes.
  std::vector<LinePanel> curves{{"", "team return / sweep's", {}},
                                {"", "PoI accuracy", {}, 0.0, 1.0},
                                {"", "most-informative actions (gain)", {}, 0.0, 1.0}};
  std::vector<Series> pareto;
  std::set<std::string> baseline_points;
  auto cell = [](const Stat& m, int decimals) {
    if (std::isnan(m.mean)) return std::string("–");
    return fmt::format("{:.{}f} ± {:.{}f}", m.mean, decimals, m.sd, decimals);
  };
  for (const auto& s : spec.settings) {
    std::map<std::string, std::vector<double>> values;
    std::vector<int64_t> seeds;
    std::map<int64_t, std::vector<double>> ret, acc, mia;
    for (int64_t seed : spec.seeds) {
      const auto dir = run_dir(out, s, seed);
      if (!finished(dir)) continue;
      seeds.push_back(seed);
      const auto f = figures(read_json(dir / "eval" / "evaluation.json").at("policies").at("dqn"));
      for (const auto& k : kFigures) values[k].push_back(f.at(k));
      for (const auto& [round, v] : csv_column(dir / "metrics.csv", "eval_return")) ret[round].push_back(v);
      for (const auto& [round, v] : csv_column(dir / "metrics.csv", "eval_accuracy")) acc[round].push_back(v);
      for (const auto& [round, v] : csv_column(dir / "metrics.csv", "eval_mia_accuracy")) mia[round].push_back(v);
    }
    if (seeds.empty()) continue;
    // Excess travel from this setting's sweep and clairvoyant rows, when evaluated.
    std::map<std::string, std::map<std::string, double>> base;
    const auto base_json = fs::path(out) / s.name / "baselines" / "evaluation.json";
    if (fs::exists(base_json)) {
      const auto evaluation = read_json(base_json);
      for (const auto& [name, p] : evaluation.at("policies").items()) base[name] = figures(p);
    }
    auto excess = [&](double path) {
      if (!base.count("sweep") || !base.count("clairvoyant")) return std::nan("");
      const double span = base["sweep"]["path_length"] - base["clairvoyant"]["path_length"];
      return span != 0 ? (path - base["clairvoyant"]["path_length"]) / span : std::nan("");
    };
    nlohmann::json js;
    js["config"] = s.config;
    js["set"] = s.sets;
    js["seeds"] = seeds;
    for (const auto& k : kFigures) {
      const auto m = stat_of(values[k]);
      js["dqn"][k] = {{"mean", std::isnan(m.mean) ? nlohmann::json(nullptr) : nlohmann::json(m.mean)},
                      {"sd", std::isnan(m.sd) ? nlohmann::json(nullptr) : nlohmann::json(m.sd)},
                      {"per_seed", values[k]}};
    }
    const auto path = stat_of(values["path_length"]);
    const double ex = excess(path.mean);
    js["dqn"]["excess_travel"] = std::isnan(ex) ? nlohmann::json(nullptr) : nlohmann::json(ex);
    const double lowest_agreement = *std::min_element(values["agreement"].begin(), values["agreement"].end());
    const double lowest_reward_agreement =
        *std::min_element(values["agreement_reward"].begin(), values["agreement_reward"].end());
    md += fmt::format("| {} | dqn | {} | {} | {} | {} | {} | {} | {} | {:.3f} / {:.3f} | {} |\n", s.name,
                      cell(stat_of(values["accuracy"]), 3), cell(path, 1),
                      std::isnan(ex) ? std::string("–") : fmt::format("{:.2f}", ex),
                      cell(stat_of(values["observations"]), 2), cell(stat_of(values["team_return"]), 3),
                      cell(stat_of(values["mia_gain"]), 3), cell(stat_of(values["mia_reward"]), 3), lowest_agreement,
                      lowest_reward_agreement, fmt::join(seeds, ", "));
    for (const auto& [name, f] : base) {
      js["baselines"][name] = f;
      const double bex = excess(f.at("path_length"));
      md += fmt::format("| {} | {} | {:.3f} | {:.1f} | {} | {:.2f} | {:.3f} | {:.3f} | {:.3f} | {:.3f} / {:.3f} | |\n",
                        s.name, name, f.at("accuracy"), f.at("path_length"),
                        std::isnan(bex) ? std::string("–") : fmt::format("{:.2f}", bex), f.at("observations"),
                        f.at("team_return"), f.at("mia_gain"), f.at("mia_reward"), f.at("agreement"),
                        f.at("agreement_reward"));
      if (!baseline_points.count(name)) {  // accuracy and path do not depend on the setting's reward
        baseline_points.insert(name);
        pareto.push_back({name, {f.at("path_length")}, {f.at("accuracy")}});
      }
    }
    summary["settings"][s.name] = js;
    pareto.push_back({s.name + " (dqn)", {path.mean}, {stat_of(values["accuracy"]).mean}});
    auto add_curve = [&](LinePanel& panel, const std::map<int64_t, std::vector<double>>& by_round) {
      Series c{s.name, {}, {}, {}};
      for (const auto& [round, v] : by_round) {
        const auto m = stat_of(v);
        c.x.push_back(static_cast<double>(round));
        c.y.push_back(m.mean);
        c.sd.push_back(m.sd);
      }
      panel.series.push_back(c);
    };
    const bool scaled = base.count("sweep") && base["sweep"].at("team_return") != 0;
    if (scaled)
      for (auto& [round, v] : ret)
        for (double& x : v) x /= base["sweep"].at("team_return");
    add_curve(curves[0], ret);
    if (!scaled) curves[0].series.back().name += " (unscaled: no sweep baseline)";
    add_curve(curves[1], acc);
    add_curve(curves[2], mia);
  }
  write_file_atomic((fs::path(out) / "summary.json").string(), summary.dump(2) + "\n");
  write_file_atomic((fs::path(out) / "summary.md").string(), md);
  plot_line_panels(curves, "learnt teams: greedy evaluation during training (mean +/- sd over seeds)", "round",
                   (fs::path(out) / "curves.png").string(), 520, 420);
  // The whole plane, and its top (where the accurate policies crowd) with the same x axis.
  LinePanel plane{"every setting's learnt team (mean over seeds) and the baselines", "PoI accuracy", pareto};
  plane.point_labels = true;
  LinePanel top{"the same, accuracy above 0.93", "PoI accuracy", {}, 0.93, 1.0};
  top.point_labels = true;
  for (const auto& p : pareto)
    if (p.y[0] >= 0.93) top.series.push_back(p);
  plot_line_panels({plane, top}, "accuracy against travel", "path length (m)", (fs::path(out) / "pareto.png").string(),
                   900, 520, 1);
  return md;
}

}  // namespace m2as::trainers
