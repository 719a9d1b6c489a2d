// Tests of trainers/world/src/world_config.cpp, the environment's configuration (configs/env.yaml): every world
// key written out, the class table of docs/design.md#world, overrides and custom class tables, errors that
// name the file and the key, and real maps relative to the working directory.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <filesystem>
#include <functional>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "m2as/envs/world/world.h"
#include "m2as/trainers/run/config.h"
#include "m2as/trainers/vae/pretrain.h"
#include "m2as/trainers/world/world_config.h"
#include "test_util.h"

namespace fs = std::filesystem;
using namespace m2as;
using namespace m2as::envs;
using m2as::testing::env_config_path;
using m2as::testing::error_of;
using m2as::trainers::Config;

TEST(EnvConfig, TheConfigFileWritesOutEveryWorldKey) {
  auto c = Config::load(env_config_path());
  const auto cfg = trainers::read_env_data_config(c);
  // Every key the reader knows (the resolved config) is spelled out in the file.
  auto file = Config::load(env_config_path());
  const YAML::Node resolved = YAML::Load(cfg.resolved_yaml);
  std::function<void(const YAML::Node&, const std::string&)> walk = [&](const YAML::Node& n, const std::string& key) {
    if (n.IsMap() && key != "world.colours" && key != "world.materials") {
      for (const auto& kv : n) walk(kv.second, (key.empty() ? "" : key + ".") + kv.first.as<std::string>());
      return;
    }
    EXPECT_TRUE(file.has(key) || key == "world.objects.class_ids") << key << " is not in " << env_config_path();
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
  auto c = Config::load(env_config_path());
  c.apply_override("data.dir=/tmp/env");
  const auto p = trainers::read_pretrain_config(c);
  EXPECT_EQ(p.data.dataset, "env");
  EXPECT_EQ(p.model.trunk_hidden(), (std::vector<int64_t>{256, 128}));
  EXPECT_EQ(p.likelihood.at("proximity"), torch_modules::Likelihood::kGaussian);
  // ...but still rejects a typo outside the world.
  auto bad = Config::load(env_config_path());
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

TEST(EnvConfig, ANoisyMaterialIsAReflectivityAndASpread) {
  auto c = Config::parse(
      "world:\n"
      "  materials: {matte: 0.45, noise: {reflectivity: 0.55, spread: 0.35}}\n"
      "  classes:\n"
      "    - {name: a, colour: blue, shape: round, material: noise}\n"
      "    - {name: b, colour: red, shape: round, material: matte}\n",
      "distractor.yaml");
  const auto w = trainers::read_world_section(c);
  EXPECT_EQ(w.classes().reflectivity(0), 0.55);
  EXPECT_EQ(w.classes().spread(0), 0.35);
  EXPECT_EQ(w.classes().spread(1), 0.0);
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"world: {materials: {matte: 0.45, shiny: 0.6, noise: {reflectivity: 0.5, spread: -0.1}}}",
       "key 'world.materials.noise.spread': expected a positive half-width, got '-0.1'"},
      {"world: {materials: {matte: 0.45, shiny: 0.6, noise: {reflectivity: 0.5}}}",
       "key 'world.materials.noise': expected {reflectivity, spread}"},
      {"world: {materials: {matte: 0.45, shiny: 0.6, noise: {reflectivity: 0.5, spread: 0.1, seed: 3}}}",
       "key 'world.materials.noise.seed': unknown key"},
      {"world: {materials: {matte: 0.45, shiny: 0.6, noise: {reflectivity: 0.8, spread: 0.3}}}",
       "key 'world.materials.noise.spread'"}};
  for (const auto& [yaml, expected] : cases) {
    auto bad = Config::parse(yaml, "env.yaml");
    try {
      trainers::read_world_section(bad);
      ADD_FAILURE() << yaml << ": no error";
    } catch (const m2as::Error& e) {
      EXPECT_NE(std::string(e.what()).find(expected), std::string::npos) << e.what();
    }
  }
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
  const fs::path maps = m2as::testing::maps_dir();
  if (!fs::exists(maps / "turtlebot3_world.yaml")) GTEST_SKIP() << "no " << maps;
  const auto cwd = fs::current_path();
  fs::current_path(maps);
  auto c = Config::parse("world: {map: turtlebot3_world.yaml}", "configs/env.yaml");
  WorldOptions w;
  EXPECT_NO_THROW(w = trainers::read_world_section(c));
  fs::current_path(cwd);
  EXPECT_EQ(w.map_yaml(), "turtlebot3_world.yaml");
}
