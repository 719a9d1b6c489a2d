// Tests of envs/world/src/ros_map.cpp, the ROS map_server loader of docs/design.md#world: the real maps of
// maps/, trinary thresholds and negate on small images, and broken copies whose errors
// name the file and the key.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "m2as/core/error.h"
#include "m2as/envs/world/ros_map.h"
#include "test_util.h"

using namespace m2as::envs;
namespace fs = std::filesystem;
using m2as::testing::TempDir;

namespace {

fs::path maps_dir() { return m2as::testing::maps_dir(); }

#define REQUIRE_MAPS() \
  if (!fs::exists(maps_dir() / "turtlebot3_world.yaml")) GTEST_SKIP() << "no maps at " << maps_dir()

const char* kGoodYaml =
    "image: turtlebot3_world.pgm\n"
    "resolution: 0.050000\n"
    "origin: [-10.000000, -10.000000, 0.000000]\n"
    "negate: 0\n"
    "occupied_thresh: 0.65\n"
    "free_thresh: 0.196\n";

/// Expects load_ros_map(path) to throw an m2as::Error whose message holds every needle.
void expect_error(const std::string& path, const std::vector<std::string>& needles) {
  try {
    load_ros_map(path);
    ADD_FAILURE() << "expected an error for " << path;
  } catch (const m2as::Error& e) {
    for (const auto& n : needles) EXPECT_NE(std::string(e.what()).find(n), std::string::npos) << e.what();
  }
}

std::string replace(std::string s, const std::string& from, const std::string& to) {
  const auto at = s.find(from);
  if (at != std::string::npos) s.replace(at, from.size(), to);
  return s;
}

}  // namespace

TEST(RosMap, LoadsTurtlebot3World) {
  REQUIRE_MAPS();
  const GridMap map = load_ros_map((maps_dir() / "turtlebot3_world.yaml").string());
  EXPECT_EQ(map.width(), 384);
  EXPECT_EQ(map.height(), 384);
  EXPECT_DOUBLE_EQ(map.resolution(), 0.05);
  EXPECT_DOUBLE_EQ(map.origin().x(), -10.0);
  EXPECT_DOUBLE_EQ(map.origin().y(), -10.0);
  EXPECT_GT(map.count(CellState::kFree), 1000);
  EXPECT_GT(map.count(CellState::kUnknown), 1000);  // SLAM map: grey 205 is unknown
  EXPECT_GT(map.count(CellState::kOccupied), 100);
  EXPECT_EQ(map.count(CellState::kFree) + map.count(CellState::kUnknown) + map.count(CellState::kOccupied), 384 * 384);
  // World <-> cell: the origin is the lower left corner of cell (0, 0).
  EXPECT_EQ(map.world_to_cell({-10.0 + 1e-9, -10.0 + 1e-9}), (Cell{0, 0}));
  EXPECT_EQ(map.world_to_cell({-10.0 + 0.05 * 3.5, -10.0 + 0.05 * 7.5}), (Cell{3, 7}));
  EXPECT_NEAR(map.cell_to_world({3, 7}).x(), -10.0 + 0.175, 1e-12);
  EXPECT_NEAR(map.diagonal(), std::hypot(19.2, 19.2), 1e-9);
}

TEST(RosMap, LoadsTheOfficePlan) {
  REQUIRE_MAPS();
  const GridMap map = load_ros_map((maps_dir() / "office.yaml").string());
  EXPECT_EQ(map.width(), 1202);
  EXPECT_EQ(map.height(), 1337);
  EXPECT_NEAR(map.resolution(), 0.011611161, 1e-12);
  EXPECT_DOUBLE_EQ(map.origin().x(), 0.0);
  EXPECT_GT(map.count(CellState::kFree), 100000);
  EXPECT_GT(map.count(CellState::kOccupied), 1000);
}

TEST(RosMap, TrinaryThresholdsAndNegateOnAPng) {
  TempDir dir;
  // One row, left to right: v = 0, 128, 205, 254, 255 (the image's first row is the map's top).
  cv::Mat img(1, 5, CV_8U);
  const uint8_t v[5] = {0, 128, 205, 254, 255};
  for (int i = 0; i < 5; ++i) img.at<uint8_t>(0, i) = v[i];
  cv::imwrite((dir.path / "row.png").string(), img);
  const std::string yaml =
      "image: row.png\nresolution: 0.5\norigin: [1, 2, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";
  const GridMap map = load_ros_map(dir.write("row.yaml", yaml));
  // p = (255 - v) / 255 = 1, .498, .196 (just above free_thresh), .0039, 0.
  EXPECT_EQ(map.at(0, 0), CellState::kOccupied);
  EXPECT_EQ(map.at(1, 0), CellState::kUnknown);
  EXPECT_EQ(map.at(2, 0), CellState::kUnknown);
  EXPECT_EQ(map.at(3, 0), CellState::kFree);
  EXPECT_EQ(map.at(4, 0), CellState::kFree);
  EXPECT_DOUBLE_EQ(map.origin().y(), 2.0);
  // negate: p = v / 255.
  const GridMap neg = load_ros_map(dir.write("neg.yaml", replace(yaml, "negate: 0", "negate: 1")));
  EXPECT_EQ(neg.at(0, 0), CellState::kFree);
  EXPECT_EQ(neg.at(1, 0), CellState::kUnknown);
  EXPECT_EQ(neg.at(4, 0), CellState::kOccupied);
}

TEST(RosMap, ImageRowsAreFlippedSoTheTopRowIsTheMapsTop) {
  TempDir dir;
  cv::Mat img(2, 1, CV_8U);
  img.at<uint8_t>(0, 0) = 0;    // top: occupied
  img.at<uint8_t>(1, 0) = 254;  // bottom: free
  cv::imwrite((dir.path / "col.pgm").string(), img);
  const GridMap map = load_ros_map(dir.write(
      "col.yaml",
      "image: col.pgm\nresolution: 1\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"));
  EXPECT_EQ(map.at(0, 1), CellState::kOccupied);
  EXPECT_EQ(map.at(0, 0), CellState::kFree);
}

TEST(RosMap, BrokenCopiesGiveErrorsNamingFileAndKey) {
  REQUIRE_MAPS();
  TempDir dir;
  fs::copy_file(maps_dir() / "turtlebot3_world.pgm", dir.path / "turtlebot3_world.pgm");
  const std::string good = dir.write("good.yaml", kGoodYaml);
  EXPECT_NO_THROW(load_ros_map(good));

  const std::string missing = dir.write("missing.yaml", replace(kGoodYaml, "resolution: 0.050000\n", ""));
  expect_error(missing, {missing, "key 'resolution'", "missing"});
  const std::string bad_type = dir.write("bad_type.yaml", replace(kGoodYaml, "0.050000", "fine"));
  expect_error(bad_type, {bad_type, "key 'resolution'", "expected a positive number", "'fine'"});
  const std::string negative = dir.write("negative.yaml", replace(kGoodYaml, "0.050000", "-1"));
  expect_error(negative, {"key 'resolution'", "got -1"});
  const std::string origin = dir.write("origin.yaml", replace(kGoodYaml, "[-10.000000, -10.000000, 0.000000]", "here"));
  expect_error(origin, {"key 'origin'", "expected a list"});
  const std::string negate = dir.write("negate.yaml", replace(kGoodYaml, "negate: 0", "negate: maybe"));
  expect_error(negate, {"key 'negate'", "'maybe'"});
  const std::string thresh = dir.write("thresh.yaml", replace(kGoodYaml, "free_thresh: 0.196", "free_thresh: 1.5"));
  expect_error(thresh, {"key 'free_thresh'", "[0, 1]"});
  const std::string no_image = dir.write("no_image.yaml", replace(kGoodYaml, "turtlebot3_world.pgm", "nowhere.pgm"));
  expect_error(no_image, {no_image, "key 'image'", "nowhere.pgm", "not found"});
  const std::string mode = dir.write("mode.yaml", std::string(kGoodYaml) + "mode: raw\n");
  expect_error(mode, {"key 'mode'", "'raw'"});

  dir.write("garbage.pgm", "this is not an image");
  const std::string garbage = dir.write("garbage.yaml", replace(kGoodYaml, "turtlebot3_world.pgm", "garbage.pgm"));
  expect_error(garbage, {"key 'image'", "cannot read image"});

  cv::imwrite((dir.path / "walls.pgm").string(), cv::Mat(16, 16, CV_8U, cv::Scalar(0)));
  const std::string walls = dir.write("walls.yaml", replace(kGoodYaml, "turtlebot3_world.pgm", "walls.pgm"));
  expect_error(walls, {walls, "key 'image'", "no free cell"});

  const std::string not_yaml = dir.write("not_yaml.yaml", "image: [unclosed\n");
  expect_error(not_yaml, {not_yaml});
  expect_error((dir.path / "absent.yaml").string(), {"absent.yaml", "not found"});
}
