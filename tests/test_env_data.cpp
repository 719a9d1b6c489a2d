// The `env` data set of docs/design.md#data-sets (envs/env_data.h) and the environment's configuration
// (trainers/env_config.h): shapes, key order, labels, value range, balance and determinism;
// config errors that name the file and key; the generate-data command; and a short pretraining
// run on generated data that shows the identifiability pattern of docs/design.md#world.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <numeric>
#include <sstream>

#include "m2as/core/error.h"
#include "m2as/envs/env_data.h"
#include "m2as/trainers/checkpoint.h"
#include "m2as/trainers/config.h"
#include "m2as/trainers/env_config.h"
#include "m2as/trainers/pretrain.h"
#include "m2as/trainers/vae_evaluation.h"
#include "test_util.h"

namespace fs = std::filesystem;
using namespace m2as;
using namespace m2as::envs;
using m2as::trainers::Config;

using m2as::testing::error_of;
using m2as::testing::fresh_dir;
using m2as::testing::read_text;

namespace {

EnvDataOptions small_data(uint64_t seed = 5) { return EnvDataOptions().samples(400).worlds(8).seed(seed); }

std::string config_path() { return std::string(M2AS_SOURCE_DIR) + "/configs/env.yaml"; }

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

TEST(EnvData, KeysShapesLabelsAndValuesFollowTheStoredForm) {
  const auto [train, test] = make_env_dataset(WorldOptions(), small_data());
  EXPECT_EQ(train.size() + test.size(), 400);
  EXPECT_EQ(test.size(), 40);
  for (const auto* ds : {&train, &test}) {
    ASSERT_EQ(ds->modalities, (std::vector<std::string>{"camera", "lidar", "proximity"}));
    EXPECT_EQ(ds->dim("camera"), 96);
    EXPECT_EQ(ds->dim("lidar"), 64);
    EXPECT_EQ(ds->dim("proximity"), 64);
    for (const auto& name : ds->modalities) {
      const auto& x = ds->inputs.at(name);
      EXPECT_EQ(x.scalar_type(), torch::kFloat32);
      EXPECT_EQ(x.size(0), ds->size());
      EXPECT_GE(x.min().item<float>(), 0.0f) << name;
      EXPECT_LE(x.max().item<float>(), 1.0f) << name;
    }
    EXPECT_EQ(ds->labels.scalar_type(), torch::kInt64);
    EXPECT_GE(ds->labels.min().item<int64_t>(), 0);
    EXPECT_LT(ds->labels.max().item<int64_t>(), 4);
    ds->validate("env data");
  }
  // The stored form keeps the key order: camera, lidar, proximity, then label.
  auto dir = fresh_dir("env_data_store");
  data::save_dataset(train, (dir / "train.pt").string());
  EXPECT_EQ(data::load_dataset((dir / "train.pt").string()).modalities, train.modalities);
  fs::remove_all(dir);
}

TEST(EnvData, ClassesAreBalanced) {
  const auto [train, test] = make_env_dataset(WorldOptions(), small_data());
  const auto counts = torch::bincount(train.labels, {}, 4);
  for (int c = 0; c < 4; ++c) EXPECT_NEAR(counts[c].item<int64_t>(), train.size() / 4, 8) << "class " << c;
  // Unbalanced: classes as make_world draws them, still every class present.
  const auto [u, _] = make_env_dataset(WorldOptions(), small_data().balanced(false));
  const auto uc = torch::bincount(u.labels, {}, 4);
  for (int c = 0; c < 4; ++c) EXPECT_GT(uc[c].item<int64_t>(), 20) << "class " << c;
}

TEST(EnvData, SameSeedSameTensorsOtherSeedOtherTensors) {
  const auto a = make_env_dataset(WorldOptions(), small_data(5));
  const auto b = make_env_dataset(WorldOptions(), small_data(5));
  const auto c = make_env_dataset(WorldOptions(), small_data(6));
  for (const auto& name : a.first.modalities) {
    EXPECT_TRUE(torch::equal(a.first.inputs.at(name), b.first.inputs.at(name))) << name;
    EXPECT_TRUE(torch::equal(a.second.inputs.at(name), b.second.inputs.at(name))) << name;
    EXPECT_FALSE(torch::equal(a.first.inputs.at(name), c.first.inputs.at(name))) << name;
  }
  EXPECT_TRUE(torch::equal(a.first.labels, b.first.labels));
}

TEST(EnvData, ProgressCountsUpToTheTotal) {
  std::vector<int64_t> done;
  make_env_dataset(WorldOptions(), small_data(), [&](int64_t d, int64_t total) {
    EXPECT_EQ(total, 400);
    done.push_back(d);
  });
  ASSERT_EQ(done.size(), 8u);  // once per world
  EXPECT_TRUE(std::is_sorted(done.begin(), done.end()));
  EXPECT_EQ(done.back(), 400);
}

TEST(EnvData, BadOptionsNameTheKey) {
  EXPECT_NE(error_of([] { make_env_dataset(WorldOptions(), small_data().worlds(1)); }).find("'worlds'"),
            std::string::npos);
  EXPECT_NE(error_of([] { make_env_dataset(WorldOptions(), small_data().test_fraction(0.0)); }).find("'test_fraction'"),
            std::string::npos);
  EXPECT_NE(error_of([] {
              make_env_dataset(WorldOptions().objects(ObjectOptions().count(0)), small_data());
            }).find("'objects.count'"),
            std::string::npos);
  // No room: 300 objects in an 8 m x 8 m map; the error says which world gave up.
  const auto msg = error_of([] {
    make_env_dataset(WorldOptions().objects(ObjectOptions().count(300).max_attempts(20)),
                     small_data().max_world_failures(2));
  });
  EXPECT_NE(msg.find("objects.count"), std::string::npos) << msg;
  EXPECT_NE(msg.find("world 0 failed 2 times"), std::string::npos) << msg;
}

TEST(EnvConfig, TheConfigFileWritesOutEveryWorldKey) {
  auto c = Config::load(config_path());
  const auto cfg = trainers::read_env_data_config(c);
  // Every key the reader knows (the resolved config) is spelled out in the file.
  auto file = Config::load(config_path());
  const YAML::Node resolved = YAML::Load(cfg.resolved_yaml);
  std::function<void(const YAML::Node&, const std::string&)> walk = [&](const YAML::Node& n, const std::string& key) {
    if (n.IsMap() && key != "world.colours" && key != "world.materials") {
      for (const auto& kv : n) walk(kv.second, (key.empty() ? "" : key + ".") + kv.first.as<std::string>());
      return;
    }
    EXPECT_TRUE(file.has(key) || key == "world.objects.class_ids") << key << " is not in " << config_path();
  };
  walk(resolved["world"], "world");
  // docs/design.md#world's table: 4 classes, colour / shape / material as in the spec.
  const auto& t = cfg.world.classes();
  ASSERT_EQ(t.size(), 4);
  const std::vector<std::tuple<std::string, Shape, std::string>> spec = {{"green", Shape::kRound, "matte"},
                                                                         {"red", Shape::kEdgy, "matte"},
                                                                         {"red", Shape::kRound, "matte"},
                                                                         {"red", Shape::kRound, "shiny"}};
  for (int k = 0; k < 4; ++k) {
    EXPECT_EQ(t.classes[k].colour, std::get<0>(spec[k]));
    EXPECT_EQ(t.shape(k), std::get<1>(spec[k]));
    EXPECT_EQ(t.classes[k].material, std::get<2>(spec[k]));
  }
  EXPECT_EQ(cfg.world.robots().modalities(), WorldOptions().robots().modalities());
  EXPECT_EQ(cfg.world.sensors().dim(envs::Modality::kCamera), 96);
  EXPECT_EQ(cfg.world.sensors().dim(envs::Modality::kLidar), 64);
  EXPECT_EQ(cfg.world.sensors().dim(envs::Modality::kProximity), 64);
  EXPECT_EQ(cfg.data.samples(), 30000);
  EXPECT_TRUE(cfg.data.balanced());
  EXPECT_NE(cfg.resolved_yaml.find("red shiny cylinder"), std::string::npos) << cfg.resolved_yaml;
  // The struct defaults come out when the file leaves a key out.
  auto empty = Config::parse("{}", "empty.yaml");
  const auto d = trainers::read_env_data_config(empty).world;
  EXPECT_EQ(d.observation().standoff(), WorldOptions().observation().standoff());
  EXPECT_EQ(d.classes().rgb(0), WorldOptions().classes().rgb(0));
}

TEST(EnvConfig, PretrainReadsTheSameFileAndIgnoresTheWorld) {
  auto c = Config::load(config_path());
  c.apply_override("data.dir=/tmp/env");
  const auto p = trainers::read_pretrain_config(c);
  EXPECT_EQ(p.data.dataset, "env");
  EXPECT_EQ(p.model.trunk_hidden(), (std::vector<int64_t>{256, 128}));
  EXPECT_EQ(p.likelihood.at("proximity"), torch_modules::Likelihood::kGaussian);
  // ...but still rejects a typo outside the world.
  auto bad = Config::load(config_path());
  bad.apply_override("model.latnt_dim=3");
  EXPECT_NE(error_of([&] { trainers::read_pretrain_config(bad); }).find("'model.latnt_dim'"), std::string::npos);
}

TEST(EnvConfig, OverridesAndCustomClassTablesReachTheOptions) {
  auto c = Config::parse(
      "world:\n"
      "  sensors: {lidar: {beams: 32}, camera: {shading: flat, wall_colour: [0.1, 0.2, 0.3]}}\n"
      "  robots: {modalities: [lidar, lidar]}\n"
      "  colours: {blue: [0, 0, 1], white: [1, 1, 1]}\n"
      "  materials: {wood: 0.4}\n"
      "  classes:\n"
      "    - {name: a, colour: blue, shape: edgy, material: wood}\n"
      "    - {name: b, colour: white, shape: round, material: wood}\n"
      "  objects: {count: 4, class_ids: [0, 1, 1, 0]}\n",
      "custom.yaml");
  const auto w = trainers::read_world_section(c);
  EXPECT_EQ(w.sensors().lidar().beams(), 32);
  EXPECT_EQ(w.sensors().camera().shading(), CameraShading::kFlat);
  EXPECT_EQ(w.sensors().camera().wall_colour(), Eigen::Vector3d(0.1, 0.2, 0.3));
  EXPECT_EQ(w.robots().modalities(), (std::vector<envs::Modality>{envs::Modality::kLidar, envs::Modality::kLidar}));
  ASSERT_EQ(w.classes().size(), 2);
  EXPECT_EQ(w.classes().shape(0), Shape::kEdgy);
  EXPECT_EQ(w.classes().reflectivity(1), 0.4);
  EXPECT_EQ(w.objects().class_ids(), (std::vector<int>{0, 1, 1, 0}));
  const World world = make_world(w, 3);
  EXPECT_EQ(world.objects[2].class_id, 1);
}

TEST(EnvConfig, ErrorsNameTheFileAndTheKey) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"world: {classes: [{name: a, colour: green, shape: round, material: matte},"
       " {name: b, colour: red, shape: round, material: matte},"
       " {name: c, colour: purple, shape: round, material: matte}]}",
       "env.yaml: key 'world.classes[2].colour': unknown colour 'purple' (known: blue, green, red, white, yellow)"},
      {"world: {classes: [{name: a, colour: green, shape: oval, material: matte}]}",
       "key 'world.classes[0].shape': expected round or edgy, got 'oval'"},
      {"world: {classes: [{name: a, colour: green, shape: round, material: velvet}]}",
       "key 'world.classes[0].material': unknown material 'velvet'"},
      {"world: {classes: [{name: a, colour: green, shape: round}]}", "key 'world.classes[0].material': missing"},
      {"world: {classes: [{name: a, colour: green, shape: round, material: matte, size: 3}]}",
       "key 'world.classes[0].size': unknown key"},
      {"world: {classes: []}", "key 'world.classes': expected a list of classes"},
      {"world: {colours: {red: [1.5, 0, 0]}}", "key 'world.colours.red': expected [r, g, b] with each value in [0, 1]"},
      {"world: {materials: {matte: -1}}", "key 'world.materials.matte': expected a reflectivity in [0, 1]"},
      {"world: {sensors: {lidar: {beams: -3}}}",
       "env.yaml: key 'world.sensors.lidar.beams': expected a positive integer, got '-3'"},
      {"world: {sensors: {camera: {width: 0}}}", "key 'world.sensors.camera.width': expected a positive integer"},
      {"world: {sensors: {camera: {fov: 4}}}", "key 'world.sensors.camera.fov': expected an angle in (0, pi)"},
      {"world: {sensors: {camera: {shading: phong}}}", "key 'world.sensors.camera.shading': expected one of flat"},
      {"world: {sensors: {lidar: {beam: 3}}}", "env.yaml: unknown key 'world.sensors.lidar.beam'"},
      {"world: {objects: {count: 0}}", "key 'world.objects.count': expected a positive integer, got '0'"},
      {"world: {objects: {class_ids: [0, 7]}}", "key 'world.objects.class_ids': expected a list of integers in [0, 3]"},
      {"world: {objects: {class_ids: [0, 1]}}", "key 'world.objects.class_ids': expected one class id per object"},
      {"world: {robots: {modalities: [camera, sonar]}}",
       "key 'world.robots.modalities[1]': expected camera, lidar or proximity, got 'sonar'"},
      {"world: {robots: {modalities: []}}", "key 'world.robots.modalities': expected a list of modalities"},
      {"world: {observation: {standoff: 0.2}}", "key 'world.observation.standoff': expected a distance above"},
      {"world: {generator: {width: 0.1}}", "key 'world.generator.width': expected at least 10 cells"},
      {"world: {map: no/such/map.yaml}", "key 'world.map': no map_server YAML file 'no/such/map.yaml'"},
      {"data: {samples: 1}", "key 'data.samples'"},
      {"data: {generate: {worlds: 1}}", "key 'data.generate.worlds'"},
      {"data: {generate: {wrlds: 3}}", "unknown key 'data.generate.wrlds'"},
      {"data: {dataset: mog}", "key 'data.dataset': expected one of env"},
  };
  for (const auto& [yaml, expected] : cases) {
    auto c = Config::parse(yaml, "configs/env.yaml");
    const auto msg = error_of([&] { trainers::read_env_data_config(c); });
    EXPECT_NE(msg.find(expected), std::string::npos) << yaml << "\n  gave: " << msg;
  }
  // Sections of other commands are not generate-data's business.
  auto other = Config::parse("model: {whatever: 1}\ntrain: {epochs: 3}\ndata: {dir: x}\n", "configs/env.yaml");
  EXPECT_NO_THROW(trainers::read_env_data_config(other));
}

TEST(EnvConfig, RealMapsLoadFromPathsRelativeToTheWorkingDirectory) {
  const fs::path maps = fs::path(M2AS_SOURCE_DIR) / ".." / "shared" / "maps";
  if (!fs::exists(maps / "turtlebot3_world.yaml")) GTEST_SKIP() << "no " << maps;
  const auto cwd = fs::current_path();
  fs::current_path(maps);
  auto c = Config::parse("world: {map: turtlebot3_world.yaml}", "configs/env.yaml");
  WorldOptions w;
  EXPECT_NO_THROW(w = trainers::read_world_section(c));
  fs::current_path(cwd);
  EXPECT_EQ(w.map_yaml(), "turtlebot3_world.yaml");
}

TEST(EnvCli, GenerateDataWritesBothSplitsAndABadConfigWritesNothing) {
  auto dir = fresh_dir("env_cli");
  std::ofstream(dir / "small.yaml") << "world: {objects: {count: 4}}\ndata: {samples: 120, generate: {worlds: 4}}\n";
  const auto out = dir / "data";
  const auto run = [&](const std::string& args) {
    const auto cmd = std::string(M2AS_CLI) + " generate-data " + args + " > " + (dir / "log.txt").string() + " 2>&1";
    return std::system(cmd.c_str());
  };
  ASSERT_EQ(run("--config " + (dir / "small.yaml").string() + " --out " + out.string() + " --samples 200 --seed 4"), 0)
      << read_text(dir / "log.txt");
  EXPECT_NE(read_text(dir / "log.txt").find("generate-data  samples 200/200"), std::string::npos)
      << read_text(dir / "log.txt");
  const auto train = data::load_dataset((out / "train.pt").string());
  const auto test = data::load_dataset((out / "test.pt").string());
  EXPECT_EQ(train.size() + test.size(), 200);
  EXPECT_EQ(train.modalities, (std::vector<std::string>{"camera", "lidar", "proximity"}));
  EXPECT_NE(read_text(out / "generate.yaml").find("seed: 4"), std::string::npos);

  std::ofstream(dir / "bad.yaml") << "world: {classes: [{name: a, colour: blue, shape: cone, material: matte}]}\n";
  const auto out2 = dir / "data2";
  EXPECT_NE(run("--config " + (dir / "bad.yaml").string() + " --out " + out2.string()), 0);
  EXPECT_NE(read_text(dir / "log.txt").find("bad.yaml: key 'world.classes[0].shape'"), std::string::npos)
      << read_text(dir / "log.txt");
  EXPECT_FALSE(fs::exists(out2));
  // The built-in data sets still work without a config.
  EXPECT_EQ(run("--dataset mog --samples 200 --out " + (dir / "mog").string()), 0) << read_text(dir / "log.txt");
  EXPECT_TRUE(fs::exists(dir / "mog" / "train.pt"));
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

// docs/design.md#world's identifiability on a short run (about 45 s) of configs/env.yaml's world and
// training settings with a smaller network (trunk 128, decoders 128: the same shape at half the
// cost per sample, so more steps fit in the time). The joint, camera and proximity encoders
// settle within it; the lidar encoder recognises the cube, but its cylinders take longer to
// settle in the joint encoder's clusters (after 30 short epochs 25–80 % of them, depending on
// the machine's floating point, still sit on the cube's side of the joint classifier). So the
// pattern is checked strictly with each encoder's own classifier (what the perceived
// environment's class belief uses), the joint classifier's view only for camera and proximity,
// and the lidar's against the joint classifier strictly on the full run (PerClassCoherenceOfARun).
TEST(EnvPretrain, EachEncoderSeparatesExactlyTheClassesItsModalitiesIdentify) {
  auto dir = fresh_dir("env_pretrain");
  const std::vector<std::string> sets = {
      "data.samples=27000",  "data.dir=" + dir.string(), "train.epochs=30",           "train.checkpoint_every=30",
      "eval.elbo_samples=1", "model.trunk_hidden=[128]", "model.decoder_hidden=[128]"};
  auto c = Config::load(config_path());
  for (const auto& s : sets) c.apply_override(s);
  const auto gen = trainers::read_env_data_config(c);
  const auto [train, test] = make_env_dataset(gen.world, gen.data);
  data::save_dataset(train, (dir / "train.pt").string());
  data::save_dataset(test, (dir / "test.pt").string());
  auto p = Config::load(config_path());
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

// The full run of configs/env.yaml (README, "Environment"), when given: prints its confusion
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
