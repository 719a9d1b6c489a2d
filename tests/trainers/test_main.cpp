// Tests of trainers/main.cpp, the `m2as` command line: a bad config key or a corrupt checkpoint exits
// non-zero naming it and writes nothing; render-world writes its PNG; generate-data writes both
// splits (and nothing for a bad config).
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "m2as/data/dataset.h"
#include "test_util.h"

namespace fs = std::filesystem;
using namespace m2as;
using m2as::testing::fresh_dir;
using m2as::testing::read_text;

TEST(Cli, BadConfigKeyExitsNonZeroNamingTheKeyAndWritesNothing) {
  auto dir = fresh_dir("cli");
  std::ofstream(dir / "bad.yaml") << "train: {epohcs: 3}\n";
  const auto out = dir / "run";
  const auto cmd = std::string(M2AS_CLI) + " pretrain --config " + (dir / "bad.yaml").string() + " --out " +
                   out.string() + " > " + (dir / "log.txt").string() + " 2>&1";
  const int rc = std::system(cmd.c_str());
  EXPECT_NE(rc, 0);
  const auto log = read_text(dir / "log.txt");
  EXPECT_NE(log.find("m2as: "), std::string::npos) << log;
  EXPECT_NE(log.find("'train.epohcs'"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(out));
  fs::remove_all(dir);
}

TEST(Cli, CorruptCheckpointExportFailsCleanly) {
  auto dir = fresh_dir("cli_export");
  std::ofstream(dir / "checkpoint.pt") << "garbage";
  const auto cmd = std::string(M2AS_CLI) + " export vae --checkpoint " + (dir / "checkpoint.pt").string() + " --out " +
                   (dir / "m.pt").string() + " > " + (dir / "log.txt").string() + " 2>&1";
  EXPECT_NE(std::system(cmd.c_str()), 0);
  EXPECT_NE(read_text(dir / "log.txt").find("checkpoint.pt: not a readable m2as checkpoint"), std::string::npos)
      << read_text(dir / "log.txt");
  EXPECT_FALSE(fs::exists(dir / "m.pt"));
  fs::remove_all(dir);
}

TEST(Cli, RenderWorldCommandWritesThePng) {
  auto dir = fresh_dir("render_cli");
  const auto out = dir / "world.png";
  const auto cmd = std::string(M2AS_CLI) + " render-world --config " + M2AS_SOURCE_DIR +
                   "/configs/env.yaml --seed 3 --width 700 --out " + out.string() + " > " + (dir / "log.txt").string() +
                   " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  const cv::Mat img = cv::imread(out.string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 700);
  // A bad key: non-zero exit, the key named, no image.
  const auto out2 = dir / "bad.png";
  const auto bad = std::string(M2AS_CLI) + " render-world --config " + M2AS_SOURCE_DIR +
                   "/configs/env.yaml --set world.sensors.lidar.beams=-3 --out " + out2.string() + " > " +
                   (dir / "log.txt").string() + " 2>&1";
  EXPECT_NE(std::system(bad.c_str()), 0);
  const auto log = read_text(dir / "log.txt");
  EXPECT_NE(log.find("key 'world.sensors.lidar.beams'"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(out2));
  fs::remove_all(dir);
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
