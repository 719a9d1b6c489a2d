// ROS map_server loader (docs/design.md#maps), trinary semantics.
#include "m2as/envs/world/ros_map.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "m2as/core/error.h"

namespace m2as::envs {
namespace {

namespace fs = std::filesystem;

std::string show(const YAML::Node& node) {
  if (node.IsScalar()) return "'" + node.Scalar() + "'";
  if (node.IsSequence()) return "a list";
  if (node.IsMap()) return "a mapping";
  return "nothing";
}

[[noreturn]] void fail(const std::string& file, const std::string& key, const std::string& what) {
  throw Error(file + ": key '" + key + "': " + what);
}

const YAML::Node require(const YAML::Node& root, const std::string& file, const std::string& key) {
  const YAML::Node node = root[key];
  if (!node || node.IsNull())
    fail(file, key,
         "missing (a map_server YAML needs image, resolution, origin, negate, occupied_thresh, free_thresh)");
  return node;
}

double number(const YAML::Node& node, const std::string& file, const std::string& key, const std::string& expected) {
  double v = 0.0;
  bool ok = node.IsScalar();
  if (ok) {
    try {
      v = node.as<double>();
    } catch (const YAML::Exception&) {
      ok = false;
    }
  }
  if (!ok || !std::isfinite(v)) fail(file, key, "expected " + expected + ", got " + show(node));
  return v;
}

std::string format(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

// The keys of a map_server YAML, checked.
struct MapYaml {
  fs::path image;  // relative to the YAML's folder made absolute
  double resolution = 0, origin_x = 0, origin_y = 0;
  bool negate = false;
  double occupied_thresh = 0, free_thresh = 0;
};

// negate: 0 / 1 or a boolean.
bool read_negate(const YAML::Node& root, const std::string& file) {
  const YAML::Node negate_node = require(root, file, "negate");
  bool negate = false;
  bool ok = negate_node.IsScalar();
  if (ok) {
    try {
      const int v = negate_node.as<int>();
      ok = v == 0 || v == 1;
      negate = v == 1;
    } catch (const YAML::Exception&) {
      try {
        negate = negate_node.as<bool>();
      } catch (const YAML::Exception&) {
        ok = false;
      }
    }
  }
  if (!ok) fail(file, "negate", "expected 0 or 1, got " + show(negate_node));
  return negate;
}

MapYaml read_map_yaml(const std::string& yaml_path) {
  const std::string& file = yaml_path;
  if (!fs::exists(yaml_path)) throw Error(file + ": map YAML file not found");
  YAML::Node root;
  try {
    root = YAML::LoadFile(yaml_path);
  } catch (const YAML::Exception& e) {
    throw Error(file + ": cannot read the map YAML: " + e.what());
  }
  if (!root.IsMap()) throw Error(file + ": expected a YAML mapping of map_server keys, got " + show(root));
  MapYaml y;

  // image
  const YAML::Node image_node = require(root, file, "image");
  if (!image_node.IsScalar() || image_node.Scalar().empty())
    fail(file, "image", "expected an image file name, got " + show(image_node));
  y.image = image_node.Scalar();
  if (y.image.is_relative()) y.image = fs::path(yaml_path).parent_path() / y.image;

  // resolution
  y.resolution = number(require(root, file, "resolution"), file, "resolution", "a positive number");
  if (!(y.resolution > 0.0)) fail(file, "resolution", "expected a positive number, got " + format(y.resolution));

  // origin [x, y, yaw]
  const YAML::Node origin_node = require(root, file, "origin");
  if (!origin_node.IsSequence() || (origin_node.size() != 3 && origin_node.size() != 2))
    fail(file, "origin", "expected a list [x, y, yaw] of numbers, got " + show(origin_node));
  y.origin_x = number(origin_node[0], file, "origin", "a list [x, y, yaw] of numbers");
  y.origin_y = number(origin_node[1], file, "origin", "a list [x, y, yaw] of numbers");
  if (origin_node.size() == 3) {
    const double yaw = number(origin_node[2], file, "origin", "a list [x, y, yaw] of numbers");
    if (yaw != 0.0) fail(file, "origin", "a rotated map (yaw " + format(yaw) + ") is not supported; expected yaw 0");
  }

  y.negate = read_negate(root, file);

  y.occupied_thresh = number(require(root, file, "occupied_thresh"), file, "occupied_thresh", "a number in [0, 1]");
  if (y.occupied_thresh < 0.0 || y.occupied_thresh > 1.0)
    fail(file, "occupied_thresh", "expected a number in [0, 1], got " + format(y.occupied_thresh));
  y.free_thresh = number(require(root, file, "free_thresh"), file, "free_thresh", "a number in [0, 1]");
  if (y.free_thresh < 0.0 || y.free_thresh > 1.0)
    fail(file, "free_thresh", "expected a number in [0, 1], got " + format(y.free_thresh));
  if (y.free_thresh > y.occupied_thresh)
    fail(file, "free_thresh",
         "expected a number not above occupied_thresh (" + format(y.occupied_thresh) + "), got " +
             format(y.free_thresh));

  if (const YAML::Node mode = root["mode"]; mode && !mode.IsNull()) {
    if (!mode.IsScalar() || (mode.Scalar() != "trinary" && mode.Scalar() != "scale"))
      fail(file, "mode", "expected 'trinary' or 'scale', got " + show(mode));
  }
  return y;
}

// The map image, 8-bit with 1, 3 or 4 channels (16-bit images scaled down).
cv::Mat read_map_image(const std::string& file, const fs::path& image_path) {
  const std::string image_str = image_path.string();
  if (!fs::exists(image_path)) fail(file, "image", "image file '" + image_str + "' not found");
  cv::Mat img;
  try {
    img = cv::imread(image_str, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    fail(file, "image", "cannot read image '" + image_str + "': " + e.what());
  }
  if (img.empty()) fail(file, "image", "cannot read image '" + image_str + "' (not a PGM/PNG image OpenCV can decode)");
  if (img.depth() == CV_16U) img.convertTo(img, CV_8U, 1.0 / 257.0);
  if (img.depth() != CV_8U) fail(file, "image", "image '" + image_str + "': expected 8 or 16 bit pixels");
  const int channels = img.channels();
  if (channels != 1 && channels != 3 && channels != 4)
    fail(file, "image", "image '" + image_str + "': expected 1, 3 or 4 channels, got " + std::to_string(channels));
  return img;
}

// Trinary semantics: occupancy p = (255 − v) / 255 (v / 255 negated) above occupied_thresh is occupied, below
// free_thresh free, else unknown; a fully transparent pixel is unknown.
GridMap trinary_map(const cv::Mat& img, const MapYaml& y) {
  const int channels = img.channels();
  GridMap map(img.cols, img.rows, y.resolution, Eigen::Vector2d(y.origin_x, y.origin_y), CellState::kUnknown);
  for (int r = 0; r < img.rows; ++r) {
    const uint8_t* row = img.ptr<uint8_t>(r);
    const int map_y = img.rows - 1 - r;  // image top row is the map's top
    for (int x = 0; x < img.cols; ++x) {
      const uint8_t* px = row + x * channels;
      double v;
      if (channels == 1) {
        v = px[0];
      } else {
        v = (px[0] + px[1] + px[2]) / 3.0;
        if (channels == 4 && px[3] == 0) {  // fully transparent: unknown
          map.set(x, map_y, CellState::kUnknown);
          continue;
        }
      }
      const double p = y.negate ? v / 255.0 : (255.0 - v) / 255.0;
      CellState s = CellState::kUnknown;
      if (p > y.occupied_thresh)
        s = CellState::kOccupied;
      else if (p < y.free_thresh)
        s = CellState::kFree;
      map.set(x, map_y, s);
    }
  }
  return map;
}

}  // namespace

GridMap load_ros_map(const std::string& yaml_path) {
  const std::string& file = yaml_path;
  const MapYaml y = read_map_yaml(yaml_path);
  GridMap map = trinary_map(read_map_image(file, y.image), y);
  if (map.count(CellState::kFree) == 0)
    fail(file, "image",
         "image '" + y.image.string() + "' has no free cell (with free_thresh " + format(y.free_thresh) + ", negate " +
             (y.negate ? "1" : "0") + "); a map needs free space");
  map.set_source(yaml_path);
  return map;
}

}  // namespace m2as::envs
