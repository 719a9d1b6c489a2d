// Tests of trainers/experiment/src/experiment.cpp, `m2as experiment` (docs/active_sensing.md#experiments):
// a tiny grid of settings x seeds trained, evaluated and reported over seeds, finished runs
// skipped, a folder of another configuration refused, bad experiment files named.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "m2as/core/error.h"
#include "m2as/trainers/evaluation/statistics.h"
#include "m2as/trainers/experiment/experiment.h"
#include "test_util.h"
#include "trainers/train_util.h"

namespace fs = std::filesystem;
using namespace m2as;
using namespace m2as::trainers;
using m2as::testing::error_of;
using m2as::testing::fresh_dir;
using m2as::testing::read_text;
using m2as::testing::small_rl_yaml;
using m2as::testing::tiny_vae;

TEST(Experiment, ATinyGridWritesItsReportAndSkipsFinishedRunsWhenRunAgain) {
  auto dir = fresh_dir("experiment");
  const auto config = (dir / "rl.yaml").string();
  { std::ofstream(config) << small_rl_yaml(); }
  const auto spec_path = (dir / "grid.yaml").string();
  {
    std::ofstream(spec_path) << "vae: " << tiny_vae().path << "\nseeds: [1, 2]\nepisodes: 8\n"
                             << "baselines: [nearest, sweep, clairvoyant]\nsettings:\n"
                             << "  paper: {config: " << config << "}\n"
                             << "  equivariant: {config: " << config
                             << ", set: [agent.architecture=equivariant, train.rounds=2]}\n";
  }
  const auto spec = read_experiment(spec_path);
  ASSERT_EQ(spec.settings.size(), 2u);
  EXPECT_EQ(spec.settings[1].name, "equivariant");  // file order
  const auto out = (dir / "out").string();
  const auto start = std::chrono::steady_clock::now();
  run_experiment(spec, out);
  for (const char* setting : {"paper", "equivariant"})
    for (const char* seed : {"seed-1", "seed-2"})
      EXPECT_TRUE(fs::exists(dir / "out" / setting / seed / "eval" / "evaluation.json")) << setting << seed;
  for (const char* file : {"summary.md", "summary.json", "curves.png", "pareto.png"})
    EXPECT_TRUE(fs::exists(dir / "out" / file)) << file;
  const auto summary = nlohmann::json::parse(read_text(dir / "out" / "summary.json"));
  const auto& paper = summary.at("settings").at("paper");
  EXPECT_EQ(paper.at("runs"), (nlohmann::json{"1", "2"}));
  // The mean over seeds is the mean of the runs' own evaluations.
  const auto per_seed = paper.at("dqn").at("accuracy").at("per_seed");
  double mean = 0;
  for (int s = 1; s <= 2; ++s) {
    const auto run = nlohmann::json::parse(
        read_text(dir / "out" / "paper" / fmt::format("seed-{}", s) / "eval" / "evaluation.json"));
    mean += run.at("policies").at("dqn").at("accuracy").at("mean").get<double>() / 2;
    EXPECT_EQ(per_seed.at(s - 1).get<double>(), run.at("policies").at("dqn").at("accuracy").at("mean").get<double>());
  }
  EXPECT_DOUBLE_EQ(paper.at("dqn").at("accuracy").at("mean").get<double>(), mean);
  EXPECT_TRUE(paper.at("baselines").contains("sweep"));
  EXPECT_FALSE(paper.at("dqn").at("excess_travel").is_null());
  EXPECT_NE(read_text(dir / "out" / "summary.md").find("| equivariant | dqn |"), std::string::npos);
  // Run again: nothing is trained (the checkpoints stay as they were).
  const auto stamp = fs::last_write_time(dir / "out" / "paper" / "seed-1" / "checkpoint.pt");
  run_experiment(spec, out);
  EXPECT_EQ(fs::last_write_time(dir / "out" / "paper" / "seed-1" / "checkpoint.pt"), stamp);
  // A folder holding another configuration's run is refused, not overwritten.
  {
    std::ofstream(spec_path) << "vae: " << tiny_vae().path << "\nseeds: [1]\nepisodes: 8\nsettings:\n"
                             << "  paper: {config: " << config << ", set: [train.rounds=3]}\n";
  }
  EXPECT_THROW(run_experiment(read_experiment(spec_path), out), Error);
  // Bad experiment files name the problem.
  { std::ofstream(spec_path) << "vae: x\nseeds: [1]\nsettings: {a: {config: " << config << ", sett: []}}\n"; }
  EXPECT_THROW(read_experiment(spec_path), Error);
  { std::ofstream(spec_path) << "vae: x\nseeds: [1]\nsettings: {a: {config: " << config << ", set: [agent.lrr=1]}}\n"; }
  EXPECT_THROW(read_experiment(spec_path), Error);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::cout << "experiment: 2 settings x 2 seeds in " << seconds << " s\n";
  fs::remove_all(dir);
}

// The mean of a column of the learnt team's (dqn) rows in a run's evaluation_episodes.csv (of its eval/, or of
// another evaluation folder in the run).
double team_episodes_mean(const fs::path& run, const std::string& column, const std::string& eval = "eval") {
  std::ifstream in(run / eval / "evaluation_episodes.csv");
  std::string line;
  std::getline(in, line);
  std::vector<std::string> names;
  for (std::stringstream head(line); std::getline(head, line, ',');) names.push_back(line);
  const auto at = std::find(names.begin(), names.end(), column) - names.begin();
  double sum = 0;
  int n = 0;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    for (std::stringstream row(line); std::getline(row, line, ',');) cells.push_back(line);
    if (cells.at(0) != "dqn") continue;
    sum += std::stod(cells.at(at));
    ++n;
  }
  EXPECT_GT(n, 0) << run;
  return sum / n;
}

TEST(Experiment, SeveralM2VAEsGetTheirOwnFoldersAndTheReportPairsEverySettingWithTheReference) {
  auto dir = fresh_dir("experiment_vaes");
  const auto config = (dir / "rl.yaml").string();
  { std::ofstream(config) << small_rl_yaml(); }
  fs::copy_file(tiny_vae().path, dir / "second_vae.pt");
  const auto spec_path = (dir / "grid.yaml").string();
  {
    std::ofstream(spec_path) << "vaes: [" << tiny_vae().path << ", " << (dir / "second_vae.pt").string()
                             << "]\nseeds: [3]\nepisodes: 6\nbaselines: [nearest]\nreference: base\nsettings:\n"
                             << "  base: {config: " << config << "}\n"
                             << "  short: {config: " << config << ", set: [train.rounds=2]}\n";
  }
  const auto spec = read_experiment(spec_path);
  ASSERT_EQ(spec.vaes.size(), 2u);
  EXPECT_EQ(spec.reference, "base");
  const auto out = dir / "out";
  run_experiment(spec, out.string());
  for (const char* setting : {"base", "short"})
    for (const char* vae : {"vae-0", "vae-1"}) {
      EXPECT_TRUE(fs::exists(out / setting / vae / "seed-3" / "eval" / "evaluation.json")) << setting << vae;
      EXPECT_TRUE(fs::exists(out / setting / vae / "baselines" / "evaluation.json")) << setting << vae;
    }
  const auto summary = nlohmann::json::parse(read_text(out / "summary.json"));
  EXPECT_EQ(summary.at("settings").at("short").at("runs"), (nlohmann::json{"0/3", "1/3"}));
  // short − base over both runs' episodes: the pooled mean of the paired differences, which with
  // equal episodes per run is the difference of the teams' means.
  double expected = 0;
  for (const char* vae : {"vae-0", "vae-1"})
    expected += (team_episodes_mean(out / "short" / vae / "seed-3", "path_length") -
                 team_episodes_mean(out / "base" / vae / "seed-3", "path_length")) /
                2;
  const auto& vs = summary.at("paired").at("reference").at("short").at("policies").at("base");
  EXPECT_NEAR(vs.at("path_length").at("mean").get<double>(), expected, 1e-9);
  EXPECT_TRUE(summary.at("paired").at("baselines").at("base").at("policies").contains("nearest"));
  const auto md = read_text(out / "summary.md");
  EXPECT_NE(md.find("- short − base: accuracy"), std::string::npos) << md;
  EXPECT_NE(md.find("- base − nearest: accuracy"), std::string::npos) << md;
  // A reference that is not a setting, and a list given twice, are refused by name.
  { std::ofstream(spec_path) << "vaes: [a, a]\nseeds: [1]\nsettings: {s: {config: " << config << "}}\n"; }
  EXPECT_NE(error_of([&] { read_experiment(spec_path); }).find("'a' is listed twice"), std::string::npos);
  { std::ofstream(spec_path) << "vae: a\nreference: t\nseeds: [1]\nsettings: {s: {config: " << config << "}}\n"; }
  EXPECT_NE(error_of([&] { read_experiment(spec_path); }).find("key 'reference': 't' is not one of the settings"),
            std::string::npos);
  // A dotted name would be read as two levels of keys: refused by name, before its config is looked up.
  { std::ofstream(spec_path) << "vae: a\nseeds: [1]\nsettings: {l0.4: {config: " << config << "}}\n"; }
  EXPECT_NE(error_of([&] { read_experiment(spec_path); }).find("setting 'l0.4': a name is a folder name"),
            std::string::npos);
  fs::remove_all(dir);
}

// Zero-shot transfer (docs/active_sensing.md#experiments): the trained teams and the baselines evaluated again with a
// block's overrides, without retraining, into folders of their own, with a table and pairs of their own.
TEST(Experiment, ATransferBlockEvaluatesTheSameTeamsElsewhereAndIsReportedOnItsOwn) {
  auto dir = fresh_dir("experiment_transfer");
  const auto config = (dir / "rl.yaml").string();
  { std::ofstream(config) << small_rl_yaml(); }
  const auto spec_path = (dir / "grid.yaml").string();
  {
    std::ofstream(spec_path) << "vae: " << tiny_vae().path
                             << "\nseeds: [3]\nepisodes: 6\nbaselines: [nearest]\nreference: base\n"
                             << "transfer: {more: [world.objects.count=7]}\nsettings:\n"
                             << "  base: {config: " << config << "}\n"
                             << "  short: {config: " << config << ", set: [train.rounds=2]}\n";
  }
  const auto spec = read_experiment(spec_path);
  ASSERT_EQ(spec.transfers.size(), 1u);
  EXPECT_EQ(spec.transfers[0].sets, (std::vector<std::string>{"world.objects.count=7"}));
  const auto out = dir / "out";
  run_experiment(spec, out.string());
  for (const char* setting : {"base", "short"}) {
    EXPECT_TRUE(fs::exists(out / setting / "seed-3" / "transfer-more" / "evaluation.json")) << setting;
    EXPECT_TRUE(fs::exists(out / setting / "baselines-more" / "evaluation.json")) << setting;
  }
  // Seven objects, not the four trained on: the team makes more observations there than at home (at most 3 · 4 + 3).
  const auto run = out / "base" / "seed-3";
  const double home = team_episodes_mean(run, "observations"),
               away = team_episodes_mean(run, "observations", "transfer-more");
  EXPECT_GT(away, home);
  const auto summary = nlohmann::json::parse(read_text(out / "summary.json"));
  const auto& block = summary.at("transfer").at("more");
  EXPECT_EQ(block.at("set"), (nlohmann::json{"world.objects.count=7"}));
  EXPECT_NEAR(block.at("settings").at("base").at("dqn").at("observations").at("mean").get<double>(), away, 1e-9);
  const auto& vs = block.at("paired").at("reference").at("short").at("policies").at("base");
  EXPECT_NEAR(vs.at("path_length").at("mean").get<double>(),
              team_episodes_mean(out / "short" / "seed-3", "path_length", "transfer-more") -
                  team_episodes_mean(run, "path_length", "transfer-more"),
              1e-9);
  EXPECT_TRUE(block.at("paired").at("baselines").at("base").at("policies").contains("nearest"));
  const auto md = read_text(out / "summary.md");
  const auto at = md.find("## Transfer block `more`");
  ASSERT_NE(at, std::string::npos) << md;
  EXPECT_NE(md.find("- short − base: accuracy", at), std::string::npos) << md;
  // A block that overrides training keys, or a key the config does not have, is refused before anything runs.
  {
    std::ofstream(spec_path) << "vae: a\nseeds: [1]\ntransfer: {t: [train.rounds=3]}\nsettings: {s: {config: " << config
                             << "}}\n";
  }
  EXPECT_NE(error_of([&] { read_experiment(spec_path); }).find("transfer block 't': 'train.rounds=3'"),
            std::string::npos);
  {
    std::ofstream(spec_path) << "vae: a\nseeds: [1]\ntransfer: {t: [world.objekts.count=3]}\nsettings: {s: {config: "
                             << config << "}}\n";
  }
  const auto typo = error_of([&] { read_experiment(spec_path); });
  EXPECT_NE(typo.find("transfer block 't'"), std::string::npos) << typo;
  fs::remove_all(dir);
}

// experiments/icm_vs_kl.yaml's arms (docs/active_sensing.md#curiosity), each with its own `--set`s, on the tiny world
// with the recommended team's reward (class KL, expected, individual credit): every arm trains, evaluates and is
// reported, the ICM's arms log the boredom probe, the fronts are scored and the ICMs on readings probed.
TEST(Experiment, EveryArmOfTheCuriosityComparisonRunsOnATinyGrid) {
  // The experiment file's paths are relative to the repository's root, where it is read.
  const auto here = fs::current_path();
  fs::current_path(M2AS_SOURCE_DIR);
  const auto real = read_experiment("experiments/icm_vs_kl.yaml");
  fs::current_path(here);
  ASSERT_GE(real.settings.size(), 7u);
  auto dir = fresh_dir("experiment_icm");
  const auto config = (dir / "rl.yaml").string();
  {
    std::ofstream(config) << small_rl_yaml(
        "curiosity: {feature_dim: 8, encoder_hidden: [16], inverse_hidden: [16], forward_hidden: [16]}\n");
  }
  const auto spec_path = (dir / "grid.yaml").string();
  {
    std::ofstream spec(spec_path);
    spec << "vae: " << tiny_vae().path
         << "\nseeds: [1]\nepisodes: 8\nbaselines: [nearest, stop, tour, clairvoyant]\nreference: "
         << real.settings[0].name << "\nsettings:\n";
    for (const auto& s : real.settings) {
      std::vector<std::string> sets{"env.reward_measure=class_kl", "env.expected_reward=true",
                                    "env.team_reward=individual", "env.travel_cost=0.7", "train.rounds=2"};
      sets.insert(sets.end(), s.sets.begin(), s.sets.end());
      spec << "  " << s.name << ": {config: " << config << ", set: [" << fmt::format("{}", fmt::join(sets, ", ")) << "]"
           << (s.state_icm_from.empty() ? "" : ", state_icm_from: " + s.state_icm_from) << "}\n";
    }
    spec << "fronts:\n";
    for (const auto& f : real.fronts)
      spec << "  " << f.name << ": [" << fmt::format("{}", fmt::join(f.settings, ", ")) << "]\n";
  }
  run_experiment(read_experiment(spec_path), (dir / "out").string());
  const auto summary = nlohmann::json::parse(read_text(dir / "out" / "summary.json"));
  for (const auto& s : real.settings) {
    SCOPED_TRACE(s.name);
    EXPECT_TRUE(fs::exists(dir / "out" / s.name / "seed-1" / "eval" / "evaluation.json"));
    EXPECT_TRUE(summary.at("settings").contains(s.name));
    const bool icm = std::find(s.sets.begin(), s.sets.end(), "curiosity.icm=true") != s.sets.end();
    const auto metrics = read_text(dir / "out" / s.name / "seed-1" / "metrics.csv");
    EXPECT_EQ(metrics.find("probe_icm_reward") != std::string::npos, icm) << metrics.substr(0, 400);
    EXPECT_EQ(summary.contains("boredom") && summary.at("boredom").contains(s.name), icm);
  }
  // The boredom section: the ICM's share and the KL's, which the frozen model keeps at exactly 1.
  const auto md = read_text(dir / "out" / "summary.md");
  EXPECT_NE(md.find("## Boredom"), std::string::npos);
  EXPECT_TRUE(fs::exists(dir / "out" / "boredom.png"));
  for (const auto& [name, b] : summary.at("boredom").items())
    EXPECT_DOUBLE_EQ(b.at("class_information_last_over_first").at("mean").get<double>(), 1.0) << name;
  // The fronts: each run's area is front_area of its three teams and stop's point between clairvoyant's and tour's
  // paths, and every front but the reference's is paired with it.
  ASSERT_GE(real.fronts.size(), 4u);
  EXPECT_NE(md.find("## Accuracy-path fronts"), std::string::npos);
  EXPECT_TRUE(fs::exists(dir / "out" / "fronts.png"));
  const auto figures = [](const fs::path& file, const std::string& policy) {
    const auto p = nlohmann::json::parse(read_text(file)).at("policies").at(policy);
    return FrontPoint{p.at("path_length").at("mean").get<double>(), p.at("accuracy").at("mean").get<double>()};
  };
  const auto base = dir / "out" / real.fronts[0].settings[0] / "baselines" / "evaluation.json";
  for (const auto& f : real.fronts) {
    SCOPED_TRACE(f.name);
    std::vector<FrontPoint> points{figures(base, "stop")};
    EXPECT_DOUBLE_EQ(points[0].path, 0.0);
    for (const auto& name : f.settings)
      points.push_back(figures(dir / "out" / name / "seed-1" / "eval" / "evaluation.json", "dqn"));
    const auto& entry = summary.at("fronts").at(f.name);
    EXPECT_DOUBLE_EQ(entry.at("per_run").at("1").get<double>(),
                     front_area(points, figures(base, "clairvoyant").path, figures(base, "tour").path));
    const bool reference = std::find(f.settings.begin(), f.settings.end(), real.reference) != f.settings.end();
    EXPECT_EQ(entry.contains("minus_reference"), !reference);
  }
  for (const char* b : {"nearest", "tour", "clairvoyant"})
    EXPECT_TRUE(summary.at("fronts").at("baselines").contains(b)) << b;
  // What the embeddings hold: the ICMs on readings are probed (once: the report reads the run's file again).
  EXPECT_NE(md.find("## What the embeddings hold"), std::string::npos);
  for (const auto& s : real.settings) {
    const bool readings = std::find(s.sets.begin(), s.sets.end(), "curiosity.input=readings") != s.sets.end();
    EXPECT_EQ(summary.at("embeddings").contains(s.name), readings) << s.name;
    if (!readings) continue;
    const auto& e = summary.at("embeddings").at(s.name);
    for (const char* k : {"icm_all", "vae_all", "vae_fused"}) {
      const double a = e.at(k).at("mean").get<double>();
      EXPECT_TRUE(a >= 0 && a <= 1) << s.name << " " << k << " " << a;
    }
    EXPECT_TRUE(fs::exists(dir / "out" / s.name / "seed-1" / "embedding_probe.json"));
  }
  // The team whose state is the ICM's features (docs/design.md#icm-state) read them from its source's run.
  const auto features = std::find_if(real.settings.begin(), real.settings.end(),
                                     [](const ExperimentSetting& s) { return !s.state_icm_from.empty(); });
  ASSERT_NE(features, real.settings.end());
  const auto run_config = read_text(dir / "out" / features->name / "seed-1" / "config.yaml");
  const auto source = (dir / "out" / features->state_icm_from / "seed-1" / "checkpoint.pt").string();
  EXPECT_NE(run_config.find("state_icm: " + source), std::string::npos) << run_config;
  EXPECT_NE(run_config.find("state_features: 8"), std::string::npos) << run_config;
  // Where the observations go: every class's observations per PoI, for every setting.
  EXPECT_NE(md.find("## Where the observations go"), std::string::npos);
  EXPECT_EQ(summary.at("observations").at("classes").size(), 4u);
  EXPECT_TRUE(summary.at("observations").at("settings").contains(features->name));
  // The baselines beside the reference: stop observes nothing, tour everything (3 per PoI).
  const auto& beside = summary.at("observations").at("settings").at(real.reference).at("baselines");
  for (const auto& [name, v] : beside.at("stop").items()) EXPECT_EQ(v.get<double>(), 0.0) << name;
  for (const auto& [name, v] : beside.at("tour").items()) EXPECT_EQ(v.get<double>(), 3.0) << name;
  EXPECT_EQ(write_experiment_report(read_experiment(spec_path), (dir / "out").string()), md);
  fs::remove_all(dir);
}

TEST(ExperimentFile, ATypoIsNamedAsSuchAndNegativeSeedsAreRefused) {
  auto dir = fresh_dir("experiment_file");
  const auto config = (dir / "rl.yaml").string();
  { std::ofstream(config) << small_rl_yaml(); }
  const auto spec_path = (dir / "grid.yaml").string();
  { std::ofstream(spec_path) << "vea: x\nseeds: [1]\nsettings: {a: {config: " << config << "}}\n"; }
  const auto typo = error_of([&] { read_experiment(spec_path); });
  EXPECT_NE(typo.find("unknown key 'vea'"), std::string::npos) << typo;
  { std::ofstream(spec_path) << "vae: x\nseeds: [1, -2]\nsettings: {a: {config: " << config << "}}\n"; }
  const auto negative = error_of([&] { read_experiment(spec_path); });
  EXPECT_NE(negative.find("key 'seeds': -2 is negative"), std::string::npos) << negative;
  { std::ofstream(spec_path) << "vae: x\nseeds: [1]\nsettings: {a: {config: " << config << "}}\n"; }
  const auto spec = read_experiment(spec_path);
  EXPECT_EQ(spec.vaes, (std::vector<std::string>{"x"}));
  EXPECT_EQ(spec.seeds, (std::vector<int64_t>{1}));
  EXPECT_EQ(spec.episodes, 200);
  ASSERT_EQ(spec.settings.size(), 1u);
  EXPECT_EQ(spec.settings[0].config, config);
  // A front names settings of the file and needs the baselines its area is read between.
  {
    std::ofstream(spec_path) << "vae: x\nseeds: [1]\nbaselines: [stop, tour, clairvoyant]\nsettings: {a: {config: "
                             << config << "}}\nfronts: {f: [a, b]}\n";
  }
  const auto unknown = error_of([&] { read_experiment(spec_path); });
  EXPECT_NE(unknown.find("front 'f': 'b' is not one of the settings"), std::string::npos) << unknown;
  {
    std::ofstream(spec_path) << "vae: x\nseeds: [1]\nbaselines: [tour, clairvoyant]\nsettings: {a: {config: " << config
                             << "}}\nfronts: {f: [a]}\n";
  }
  const auto no_stop = error_of([&] { read_experiment(spec_path); });
  EXPECT_NE(no_stop.find("needs the baseline 'stop'"), std::string::npos) << no_stop;
  // The ICM a state reads comes from a setting before it that trains one on raw readings.
  {
    std::ofstream(spec_path) << "vae: x\nseeds: [1]\nsettings: {a: {config: " << config
                             << ", state_icm_from: b}, b: {config: " << config << "}}\n";
  }
  const auto later = error_of([&] { read_experiment(spec_path); });
  EXPECT_NE(later.find("setting 'a': key 'state_icm_from': 'b' is not a setting listed before it"), std::string::npos)
      << later;
  {
    std::ofstream(spec_path) << "vae: x\nseeds: [1]\nsettings: {b: {config: " << config << "}, a: {config: " << config
                             << ", state_icm_from: b}}\n";
  }
  const auto no_icm = error_of([&] { read_experiment(spec_path); });
  EXPECT_NE(no_icm.find("'b' trains no ICM on raw readings"), std::string::npos) << no_icm;
  fs::remove_all(dir);
}

TEST(ExperimentFile, EveryShippedFileReads) {
  // Each experiments/*.yaml reads as it is run, from the repository's root (keys, settings, fronts, state_icm_from).
  const auto here = fs::current_path();
  fs::current_path(M2AS_SOURCE_DIR);
  int files = 0;
  for (const auto& entry : fs::directory_iterator("experiments")) {
    if (entry.path().extension() != ".yaml") continue;
    SCOPED_TRACE(entry.path().string());
    EXPECT_NO_THROW(read_experiment(entry.path().string()));
    ++files;
  }
  fs::current_path(here);
  EXPECT_GE(files, 3);
}
