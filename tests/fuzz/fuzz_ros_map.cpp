// libFuzzer harness: the ROS map_server loader (envs/world/ros_map.h). The input is the map's YAML,
// optionally followed by a line "#image" and the image's bytes; without it the YAML's image is
// a small valid PGM. The image is written as map.pgm and map.png, so either name exercises a
// decoder.
#include "fuzz_util.h"
#include "m2as/envs/world/ros_map.h"

namespace {

const std::string kValidPgm = std::string("P5\n4 3\n255\n") + std::string(12, '\xfe');

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string input(reinterpret_cast<const char*>(data), size);
  const std::string marker = "\n#image\n";
  const size_t at = input.find(marker);
  const std::string yaml = input.substr(0, at);
  const std::string image = at == std::string::npos ? kValidPgm : input.substr(at + marker.size());
  const auto* image_bytes = reinterpret_cast<const uint8_t*>(image.data());
  m2as::fuzz::write_input("map.pgm", image_bytes, image.size());
  m2as::fuzz::write_input("map.png", image_bytes, image.size());
  const std::string path =
      m2as::fuzz::write_input("map.yaml", reinterpret_cast<const uint8_t*>(yaml.data()), yaml.size());
  try {
    m2as::envs::load_ros_map(path);
  } catch (const std::exception&) {
  }
  return 0;
}
