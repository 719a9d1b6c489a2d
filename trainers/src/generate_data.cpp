// `m2as generate-data` and `m2as render-world` (docs/design.md#data-sets, #rendering).
#include "m2as/trainers/generate_data.h"

#include <fmt/format.h>

#include <chrono>
#include <filesystem>

#include "m2as/core/atomic_file.h"
#include "m2as/core/error.h"
#include "m2as/core/image.h"
#include "m2as/data/dataset.h"
#include "m2as/data/mnist_fashion.h"
#include "m2as/data/mog.h"
#include "m2as/envs/perceived/env_data.h"
#include "m2as/envs/world/render.h"
#include "m2as/trainers/config.h"
#include "m2as/trainers/env_config.h"
#include "m2as/trainers/report.h"
#include "m2as/trainers/run_folder.h"

namespace fs = std::filesystem;

namespace m2as::trainers {
namespace {

void make_dir(const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw Error(fmt::format("{}: cannot create the folder: {}", dir, ec.message()));
}

}  // namespace

void run_generate_data(const GenerateDataOptions& o) {
  std::pair<data::Dataset, data::Dataset> splits;
  std::string resolved, dataset = o.dataset();
  if (!o.config().empty()) {
    Config c = Config::load(o.config(), o.sets());
    if (o.samples()) c.apply_override(fmt::format("data.samples={}", *o.samples()));
    if (o.seed()) c.apply_override(fmt::format("data.seed={}", *o.seed()));
    if (o.test_fraction()) c.apply_override(fmt::format("data.test_fraction={}", *o.test_fraction()));
    const EnvDataConfig cfg = read_env_data_config(c);
    resolved = cfg.resolved_yaml;
    dataset = "env";
    Progress progress("generate-data", cfg.data.samples(), "samples", "samples");
    auto last = std::chrono::steady_clock::now();
    int64_t last_done = 0;
    splits = envs::make_env_dataset(cfg.world, cfg.data, [&](int64_t done, int64_t total) {
      const auto now = std::chrono::steady_clock::now();
      if (done < total && now - last < std::chrono::seconds(2)) return;
      progress.update(done, done - last_done, {});
      last = now, last_done = done;
    });
  } else if (dataset == "mog") {
    data::MogOptions m;
    if (o.samples()) m.samples(*o.samples());
    if (o.seed()) m.seed(*o.seed());
    if (o.test_fraction()) m.test_fraction(*o.test_fraction());
    splits = data::make_mog(m);
  } else if (dataset == "mnist-fashion") {
    auto m = data::MnistFashionOptions().cache_dir(o.cache_dir());
    if (o.seed()) m.seed(*o.seed());
    if (o.test_fraction()) m.test_fraction(*o.test_fraction());
    splits = data::make_mnist_fashion(m);
  } else {
    throw Error(fmt::format("generate-data: unknown data set '{}' (mog, mnist-fashion, or --config for env)", dataset));
  }
  make_dir(o.out());
  data::save_dataset(splits.first, (fs::path(o.out()) / "train.pt").string());
  data::save_dataset(splits.second, (fs::path(o.out()) / "test.pt").string());
  if (!resolved.empty()) write_file_atomic((fs::path(o.out()) / "generate.yaml").string(), resolved);
  write_run_provenance(o.out(), {{"config", o.config()}}, torch::get_num_threads(), false);
  fmt::print(stderr, "generate-data: {}: {} train / {} test samples in {}\n", dataset, splits.first.size(),
             splits.second.size(), o.out());
}

void run_render_world(const std::string& config, const std::vector<std::string>& sets, uint64_t seed, int width,
                      const std::string& out) {
  Config c = Config::load(config, sets);
  const auto options = read_world_section(c);
  const envs::World world = envs::make_world(options, seed);
  const auto view =
      envs::approach_nearest_view(world, envs::RenderOptions().width(width).title(fmt::format("world, seed {}", seed)));
  const cv::Mat image = envs::render_world(world, view);
  const auto parent = fs::path(out).parent_path();
  if (!parent.empty()) make_dir(parent.string());
  write_image(image, out);
  fmt::print(stderr, "render-world: {} ({} objects, {} robots, {}) -> {} ({}x{})\n", config, world.num_objects(),
             world.num_robots(), world.map.source(), out, image.cols, image.rows);
}

}  // namespace m2as::trainers
