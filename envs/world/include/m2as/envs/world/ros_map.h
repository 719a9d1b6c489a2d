// Loader of ROS map_server maps (docs/design.md#maps): a YAML file with `image`, `resolution`,
// `origin`, `negate`, `occupied_thresh`, `free_thresh` (and optionally `mode`), naming a PGM or
// PNG image relative to the YAML file.
#pragma once

#include <string>

#include "m2as/envs/world/grid_map.h"

namespace m2as::envs {

/// Loads a map_server map with its trinary semantics: for a pixel value v (grey; colour images
/// are averaged over RGB; a fully transparent pixel is unknown), p = (255 − v) / 255, or v / 255
/// when `negate` is set; p > occupied_thresh → occupied, p < free_thresh → free, otherwise
/// unknown (unknown is not free). `mode` may be `trinary` (default) or `scale` (same three
/// states here); `raw` is refused. The origin's yaw must be 0.
///
/// Every bad input throws m2as::Error naming the YAML file and the key: an unreadable or
/// malformed YAML, a missing key, a value of the wrong type or range, a missing, unreadable or
/// empty image, and a map without any free cell.
GridMap load_ros_map(const std::string& yaml_path);

}  // namespace m2as::envs
