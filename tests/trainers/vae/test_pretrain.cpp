// Tests of trainers/vae/src/pretrain.cpp, the M²VAE pretraining of docs/design.md#m2vae: resume equal to an
// uninterrupted run, a resume with another model refused, a non-finite loss keeping the last good
// checkpoint, the `mog` coherence figures, and the identifiability pattern of docs/design.md#world on a
// short run on generated `env` data.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "m2as/data/dataset.h"
#include "m2as/data/mog.h"
#include "m2as/envs/perceived/env_data.h"
#include "m2as/torch_modules/naive_bayes.h"
#include "m2as/trainers/run/config.h"
#include "m2as/trainers/vae/pretrain.h"
#include "m2as/trainers/vae/vae_checkpoint.h"
#include "m2as/trainers/vae/vae_evaluation.h"
#include "m2as/trainers/world/world_config.h"
#include "test_util.h"
#include "trainers/pretrain_util.h"

namespace fs = std::filesystem;
using namespace m2as;
using namespace m2as::trainers;
using m2as::testing::env_config_path;
using m2as::testing::error_of;
using m2as::testing::fresh_dir;
using m2as::testing::read_text;
using m2as::testing::small_mog;

namespace {

// summary.json's number at section.key (NaN when it is null).
double json_number(const std::string& json, const std::string& section, const std::string& key) {
  const auto v = nlohmann::json::parse(json).at(section).at(key);
  return v.is_null() ? NAN : v.get<double>();
}

/// A one-epoch run of small_mog (its folder), made once per process: the tests that start from it
/// get a copy (copy_one_epoch_run).
const fs::path& one_epoch_run() {
  static const fs::path run = [] {
    const auto run = fresh_dir("pretrain_one_epoch") / "run";
    auto c = small_mog();
    c.apply_override("train.epochs=1");
    run_pretrain(read_pretrain_config(c), run.string(), false);
    return run;
  }();
  return run;
}

/// Copies one_epoch_run()'s files into `to` (created if needed).
void copy_one_epoch_run(const fs::path& to) {
  fs::create_directories(to);
  fs::copy(one_epoch_run(), to, fs::copy_options::recursive | fs::copy_options::overwrite_existing);
}

/// Per subset encoder, the confusion matrix [C, C] (row: true class, column: predicted class,
/// each row sums to 1) of the Gaussian naive-Bayes classifier fit on the joint encoder's training
/// means (docs/design.md#m2vae coherence), on the test means; `own`: fit on each encoder's own training means
/// instead (what the encoder separates at all, aligned or not).
std::map<std::string, torch::Tensor> confusions(torch_modules::M2VAE& model, const data::Dataset& train,
                                                const data::Dataset& test, int64_t classes, bool own = false) {
  torch::NoGradGuard no_grad;
  model->eval();
  const auto q_train = model->encode_all(trainers::model_inputs(model, train));
  const auto q_test = model->encode_all(trainers::model_inputs(model, test));
  std::map<std::string, torch::Tensor> out;
  for (size_t s = 0; s < q_test.size(); ++s) {
    torch_modules::GaussianNaiveBayes gnb;
    gnb.fit((own ? q_train[s] : q_train.back()).mu, train.labels, classes);
    const auto pred = gnb.predict(q_test[s].mu);
    auto m = torch::zeros({classes, classes}, torch::kDouble);
    for (int64_t c = 0; c < classes; ++c) {
      const auto p = pred.masked_select(test.labels == c);
      m[c] = torch::bincount(p, {}, classes).to(torch::kDouble) / std::max<int64_t>(1, p.size(0));
    }
    out[model->subset_names()[s]] = m;
  }
  return out;
}

std::string format_confusions(const std::map<std::string, torch::Tensor>& t) {
  std::ostringstream s;
  s.precision(3);
  for (const auto& [subset, m] : t) {
    s << subset << " (rows: true class, columns: predicted; accuracy " << m.diagonal().mean().item<double>() << "):\n";
    for (int64_t c = 0; c < m.size(0); ++c) {
      s << "  " << c << ":";
      for (int64_t d = 0; d < m.size(1); ++d) s << " " << std::fixed << m[c][d].item<double>();
      s << "\n";
    }
  }
  return s.str();
}

}  // namespace

TEST(Pretrain, ResumeGivesTheSameNumbersAsAnUninterruptedRun) {
  auto dir = fresh_dir("resume");
  auto full_cfg = small_mog();
  run_pretrain(read_pretrain_config(full_cfg), (dir / "full").string(), false);

  copy_one_epoch_run(dir / "split");  // the first epoch
  auto second = small_mog();
  run_pretrain(read_pretrain_config(second), (dir / "split").string(), /*resume=*/true);

  auto a = VaeCheckpoint::read((dir / "full" / "checkpoint.pt").string());
  auto b = VaeCheckpoint::read((dir / "split" / "checkpoint.pt").string());
  EXPECT_EQ(a.epoch(), 2);
  EXPECT_EQ(b.epoch(), 2);
  auto ma = a.make_model(), mb = b.make_model();
  for (const auto& p : ma->named_parameters())
    EXPECT_TRUE(torch::equal(p.value(), mb->named_parameters()[p.key()])) << p.key();
  // The metrics rows (without the timing columns) agree too.
  auto strip = [](const std::string& csv) {
    std::stringstream in(csv), out;
    std::string line;
    while (std::getline(in, line)) {
      std::stringstream fields(line);
      std::string f;
      int i = 0;
      while (std::getline(fields, f, ',')) {
        if (i != 1 && i != 2) out << f << ',';
        ++i;
      }
      out << '\n';
    }
    return out.str();
  };
  const auto ca = strip(read_text(dir / "full" / "metrics.csv"));
  EXPECT_EQ(ca, strip(read_text(dir / "split" / "metrics.csv")));
  EXPECT_EQ(std::count(ca.begin(), ca.end(), '\n'), 3);  // header + 2 epochs
  EXPECT_NE(read_text(dir / "full" / "summary.json").find("\"coherence_accuracy\""), std::string::npos);
  for (const char* f : {"config.yaml", "metrics.csv", "summary.json", "checkpoint.pt", "latent.png", "loss.png"})
    EXPECT_TRUE(fs::exists(dir / "full" / f)) << f;
  fs::remove_all(dir);
}

TEST(Pretrain, ResumeWithAnotherModelIsRefused) {
  auto dir = fresh_dir("resume_other");
  copy_one_epoch_run(dir);
  auto other = small_mog();
  other.apply_override("model.latent_dim=3");
  auto msg = error_of([&] { run_pretrain(read_pretrain_config(other), dir.string(), true); });
  EXPECT_NE(msg.find("--resume with a different model"), std::string::npos) << msg;
  fs::remove_all(dir);
}

TEST(Pretrain, NonFiniteLossStopsAndKeepsTheLastGoodCheckpoint) {
  auto dir = fresh_dir("nan");
  const auto run = dir / "run";
  // One good epoch on a data folder; then the folder's data become data whose squared error
  // overflows float32 (the config is the same, so --resume accepts it): the loss becomes inf in
  // the next epoch.
  auto [train, test] = data::make_mog(data::MogOptions().samples(400).test_fraction(0.1));
  fs::create_directories(dir / "data");
  data::save_dataset(train, (dir / "data" / "train.pt").string());
  data::save_dataset(test, (dir / "data" / "test.pt").string());
  auto first = small_mog();
  first.apply_override("data.dir=" + (dir / "data").string());
  first.apply_override("train.epochs=1");
  run_pretrain(read_pretrain_config(first), run.string(), false);
  const auto good = read_text(run / "checkpoint.pt");
  train.inputs["a"] = train.inputs["a"] * 1e30;
  data::save_dataset(train, (dir / "data" / "train.pt").string());
  auto bad = small_mog();
  bad.apply_override("data.dir=" + (dir / "data").string());
  auto msg = error_of([&] { run_pretrain(read_pretrain_config(bad), run.string(), true); });
  EXPECT_NE(msg.find("the loss is not finite"), std::string::npos) << msg;
  EXPECT_NE(msg.find("checkpoint.pt is kept"), std::string::npos) << msg;
  EXPECT_NE(msg.find("at epoch 2, batch 0"), std::string::npos) << msg;
  EXPECT_EQ(read_text(run / "checkpoint.pt"), good);
  fs::remove_all(dir);
}

TEST(Pretrain, AFolderHoldingARunIsRefusedAndResumeKeepsTheConfig) {
  auto dir = fresh_dir("pretrain_guard");
  copy_one_epoch_run(dir);
  const auto before = read_text(dir / "checkpoint.pt");
  auto again = small_mog();
  const auto refused = error_of([&] { run_pretrain(read_pretrain_config(again), dir.string(), false); });
  EXPECT_NE(refused.find("already holds a run"), std::string::npos) << refused;
  auto other = small_mog();
  other.apply_override("train.lr=0.01");
  const auto changed = error_of([&] { run_pretrain(read_pretrain_config(other), dir.string(), true); });
  EXPECT_NE(changed.find("--resume with a config that differs from the run's in 1 key(s)"), std::string::npos)
      << changed;
  EXPECT_NE(changed.find("train.lr: "), std::string::npos) << changed;
  EXPECT_EQ(read_text(dir / "checkpoint.pt"), before);  // refused before anything was written
  // --force starts over: one run's rows, not two.
  auto fresh = small_mog();
  fresh.apply_override("train.epochs=1");
  run_pretrain(read_pretrain_config(fresh), dir.string(), RunFolderOptions().force(true));
  const auto metrics = read_text(dir / "metrics.csv");
  EXPECT_EQ(std::count(metrics.begin(), metrics.end(), '\n'), 2);
  const auto prov = nlohmann::json::parse(read_text(dir / "run.json"));
  EXPECT_TRUE(prov.contains("command") && prov.contains("blas") && prov.contains("m2as"));
  fs::remove_all(dir);
}

// The acceptance figures of the `mog` default (issue 2) on a smaller, faster config: 10 epochs of
// batches of 256 at lr 0.002 (half the cost of 15 epochs of 128 at 0.001, with the same figures on
// the seeds tried, 1 to 4: a 0.88–0.91, b 0.68–0.71, a_b 0.996 or more).
TEST(PretrainConvergence, MogCrossesTheCoherenceFigures) {
  auto dir = fresh_dir("mog");
  auto c = Config::parse(
      "seed: 1\nthreads: 1\n"
      "data: {dataset: mog, samples: 30000, test_fraction: 0.05}\n"
      "model: {trunk_hidden: [128], fusion_hidden: [64], decoder_hidden: [128]}\n"
      "train: {epochs: 10, batch_size: 256, lr: 0.002}\neval: {elbo_samples: 1}\n",
      "mog_small.yaml");
  run_pretrain(read_pretrain_config(c), dir.string(), false);
  const auto summary = read_text(dir / "summary.json");
  EXPECT_GE(json_number(summary, "coherence_accuracy", "a_b"), 0.97) << summary;
  EXPECT_GE(json_number(summary, "coherence_accuracy", "a"), 0.85) << summary;
  EXPECT_GE(json_number(summary, "coherence_accuracy", "b"), 0.65) << summary;
  // The ambiguous classes bound the unimodal encoders (0 and 9 coincide in a; 5,6,7 and 8,0 in b).
  EXPECT_LE(json_number(summary, "coherence_accuracy", "a"), 0.93) << summary;
  EXPECT_LE(json_number(summary, "coherence_accuracy", "b"), 0.75) << summary;
  EXPECT_LT(json_number(summary, "test_elbo", "a_b"), 0.0);
  fs::remove_all(dir);
}

/// The identifiability checks of docs/design.md#world on confusion matrices (see confusions): the joint
/// encoder separates all four classes; each unimodal encoder recognises the class its attribute
/// identifies, and overall stays far below the joint. `false_positives`: the largest share of
/// the other classes a unimodal encoder may call its own class.
void expect_identifiability(const std::map<std::string, torch::Tensor>& t, double joint, double false_positives) {
  const std::string table = format_confusions(t);
  EXPECT_GE(t.at("camera_lidar_proximity").diagonal().mean().item<double>(), joint) << table;
  for (const auto& [subset, c] : {std::pair{"camera", 0}, {"lidar", 1}, {"proximity", 3}}) {
    const auto& m = t.at(subset);
    EXPECT_GE(m[c][c].item<double>(), 0.8) << subset << "\n" << table;
    EXPECT_LE((m.select(1, c).sum() - m[c][c]).item<double>() / 3.0, false_positives) << subset << "\n" << table;
    EXPECT_LE(m.diagonal().mean().item<double>(), 0.7) << subset << "\n" << table;
  }
}

// docs/design.md#world's identifiability on a short run (about 15 s) of configs/env.yaml's world and
// training settings with a smaller network and larger steps: trunk 64, decoders 64 (a quarter of
// the cost per sample), batches of 256 at lr 0.003, 20 epochs over 24300 samples. (With the full
// size, trunk 128 and 30 epochs of batches of 128, the run took 45 s for the same pattern; this
// one keeps it on every data and training seed tried, 1 to 6: the lidar's cube at 0.85 or more,
// the joint encoder at 0.96 or more.) The joint, camera and proximity encoders settle
// within it; the lidar encoder recognises the cube, but its cylinders take longer to settle in
// the joint encoder's clusters (after a short run a quarter to most of them, depending on the
// machine's floating point, still sit on the cube's side of the joint classifier). So the
// pattern is checked strictly with each encoder's own classifier (what the perceived
// environment's class belief uses), the joint classifier's view only for camera and proximity,
// and the lidar's against the joint classifier strictly on the full run (PerClassCoherenceOfARun).
TEST(EnvPretrain, EachEncoderSeparatesExactlyTheClassesItsModalitiesIdentify) {
  auto dir = fresh_dir("env_pretrain");
  const std::vector<std::string> sets = {
      "data.samples=27000",        "data.dir=" + dir.string(), "train.epochs=20",
      "train.checkpoint_every=20", "train.batch_size=256",     "train.lr=0.003",
      "eval.elbo_samples=1",       "model.trunk_hidden=[64]",  "model.decoder_hidden=[64]"};
  auto c = Config::load(env_config_path());
  for (const auto& s : sets) c.apply_override(s);
  const auto gen = trainers::read_env_data_config(c);
  const auto [train, test] = envs::make_env_dataset(gen.world, gen.data);
  data::save_dataset(train, (dir / "train.pt").string());
  data::save_dataset(test, (dir / "test.pt").string());
  auto p = Config::load(env_config_path());
  for (const auto& s : sets) p.apply_override(s);
  trainers::run_pretrain(trainers::read_pretrain_config(p), (dir / "run").string(), false);
  auto model = trainers::VaeCheckpoint::read((dir / "run" / "checkpoint.pt").string()).make_model();
  const auto t = confusions(model, train, test, 4);
  expect_identifiability(confusions(model, train, test, 4, /*own classifiers*/ true), 0.9, 0.1);
  EXPECT_GE(t.at("camera_lidar_proximity").diagonal().mean().item<double>(), 0.9) << format_confusions(t);
  for (const auto& [subset, c] : {std::pair{"camera", 0}, {"proximity", 3}})
    EXPECT_LE((t.at(subset).select(1, c).sum() - t.at(subset)[c][c]).item<double>() / 3.0, 0.2) << subset << "\n"
                                                                                                << format_confusions(t);
  fs::remove_all(dir);
}

// The full run of configs/env.yaml (docs/m2vae.md#world-figures), when given: prints its confusion
// matrices and checks the identifiability strictly (M2AS_ENV_RUN=runs/env M2AS_ENV_DATA=data/env
// build/bin/m2as_tests --gtest_filter=EnvPretrain.PerClass*); skipped otherwise.
TEST(EnvPretrain, PerClassCoherenceOfARun) {
  const char* run = std::getenv("M2AS_ENV_RUN");
  const char* data_dir = std::getenv("M2AS_ENV_DATA");
  if (!run || !data_dir) GTEST_SKIP() << "set M2AS_ENV_RUN and M2AS_ENV_DATA";
  const auto train = data::load_dataset((fs::path(data_dir) / "train.pt").string());
  const auto test = data::load_dataset((fs::path(data_dir) / "test.pt").string());
  auto model = trainers::VaeCheckpoint::read((fs::path(run) / "checkpoint.pt").string()).make_model();
  std::cout << "coherence: classifier fit on the joint encoder's train means\n"
            << format_confusions(confusions(model, train, test, 4))
            << "for comparison, classifiers fit on each encoder's own train means\n"
            << format_confusions(confusions(model, train, test, 4, true));
  expect_identifiability(confusions(model, train, test, 4), 0.97, 0.1);
}
