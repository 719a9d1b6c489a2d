// `m2as render-world`: a picture of a configured world (docs/design.md#rendering).
#include "m2as/trainers/world/render_world.h"

#include <fmt/format.h>

#include "m2as/core/image.h"
#include "m2as/envs/world/render.h"
#include "m2as/trainers/run/config.h"
#include "m2as/trainers/run/run_folder.h"
#include "m2as/trainers/world/world_config.h"

namespace m2as::trainers {

void run_render_world(const std::string& config, const std::vector<std::string>& sets, uint64_t seed, int width,
                      const std::string& out) {
  Config c = Config::load(config, sets);
  const auto options = read_world_section(c);
  const envs::World world = envs::make_world(options, seed);
  const auto view =
      envs::approach_nearest_view(world, envs::RenderOptions().width(width).title(fmt::format("world, seed {}", seed)));
  const cv::Mat image = envs::render_world(world, view);
  check_output_file(out, "--out", /*create=*/true);
  write_image(image, out);
  fmt::print(stderr, "render-world: {} ({} objects, {} robots, {}) -> {} ({}x{})\n", config, world.num_objects(),
             world.num_robots(), world.map.source(), out, image.cols, image.rows);
}

}  // namespace m2as::trainers
