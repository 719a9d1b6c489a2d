// `m2as generate-data`: a data set in the stored form (docs/design.md#data-sets).
#include "m2as/trainers/world/generate_data.h"

#include <fmt/format.h>

#include <chrono>
#include <filesystem>

#include "m2as/core/atomic_file.h"
#include "m2as/core/error.h"
#include "m2as/data/dataset.h"
#include "m2as/data/mnist_fashion.h"
#include "m2as/data/mog.h"
#include "m2as/envs/perceived/env_data.h"
#include "m2as/trainers/run/config.h"
#include "m2as/trainers/run/progress.h"
#include "m2as/trainers/run/provenance.h"
#include "m2as/trainers/run/run_folder.h"
#include "m2as/trainers/world/world_config.h"

namespace fs = std::filesystem;

namespace m2as::trainers {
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
  make_folder(o.out());
  data::save_dataset(splits.first, (fs::path(o.out()) / data::kTrainFile).string());
  data::save_dataset(splits.second, (fs::path(o.out()) / data::kTestFile).string());
  if (!resolved.empty()) write_file_atomic((fs::path(o.out()) / "generate.yaml").string(), resolved);
  write_run_provenance(o.out(), {{"config", o.config()}}, torch::get_num_threads(), false);
  fmt::print(stderr, "generate-data: {}: {} train / {} test samples in {}\n", dataset, splits.first.size(),
             splits.second.size(), o.out());
}

}  // namespace m2as::trainers
