// `m2as render-world`: one world of a config drawn as PNG (docs/design.md#rendering).
#include <memory>

#include "commands.h"
#include "m2as/trainers/cli/command.h"
#include "m2as/trainers/cli/options.h"
#include "m2as/trainers/run/run_folder.h"
#include "m2as/trainers/world/render_world.h"

namespace m2as::trainers::cli {
namespace {

struct Options {
  std::string config, out;
  std::vector<std::string> sets;
  int64_t seed = 1;
  int width = 1000;
};

}  // namespace

Command render_world_command() {
  return {"render-world", "draw a world of a config (map, objects, robots, sensor rays, paths) as PNG",
          [](CLI::App& app) {
            auto o = std::make_shared<Options>();
            app.add_option("--config", o->config, "YAML config with a world section (configs/env.yaml)")
                ->required()
                ->check(CLI::ExistingFile);
            app.add_option("--out", o->out, "output PNG")->required();
            app.add_option("--seed", o->seed, "the world's seed")->check(whole_number(0));
            app.add_option("--set", o->sets, "override a config key: --set world.map=maps/turtlebot3_world.yaml");
            app.add_option("--width", o->width, "image width in pixels")->check(whole_number(200, 20000));
            CommandAction a;
            a.out_folder = [o] { return parent_folder(o->out); };
            a.run = [o] {
              check_output_file(o->out, "--out");
              run_render_world(o->config, o->sets, static_cast<uint64_t>(o->seed), o->width, o->out);
            };
            return a;
          }};
}

}  // namespace m2as::trainers::cli
