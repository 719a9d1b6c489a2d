// `m2as render-world`: a picture of one world of a config (docs/design.md#rendering).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace m2as::trainers {

/// Draws world `seed` of the `world` section of `config` (with `sets` applied) as a PNG of
/// `width` pixels: map, objects, robots, their paths to the nearest object and sensor rays.
void run_render_world(const std::string& config, const std::vector<std::string>& sets, uint64_t seed, int width,
                      const std::string& out);

}  // namespace m2as::trainers
