// `m2as generate-data`: a data set as DIR/train.pt and DIR/test.pt (docs/design.md#data-sets).
#include <torch/torch.h>

#include <memory>

#include "commands.h"
#include "m2as/trainers/cli/command.h"
#include "m2as/trainers/cli/options.h"
#include "m2as/trainers/world/generate_data.h"

namespace m2as::trainers::cli {
namespace {

struct Options {
  std::string dataset = "mog", out, cache = ".cache/mnist-fashion", config;
  int64_t samples = 60000, seed = 1;
  double test_fraction = 0.01;
  std::optional<int> threads;
  std::vector<std::string> sets;
};

}  // namespace

Command generate_data_command() {
  return {
      "generate-data", "write a data set as DIR/train.pt and DIR/test.pt", [](CLI::App& app) {
        auto o = std::make_shared<Options>();
        app.add_option("--dataset", o->dataset, "mog | mnist-fashion")->check(CLI::IsMember({"mog", "mnist-fashion"}));
        app.add_option("--out", o->out, "output folder")->required();
        app.add_option("--samples", o->samples, "samples (mog; env: overrides data.samples)")
            ->check(whole_number(10, 100000000));
        app.add_option("--test-fraction", o->test_fraction, "fraction in test.pt")
            ->check(real_number(1e-4, 0.5, false));
        app.add_option("--seed", o->seed, "seed")->check(whole_number(0));
        app.add_option("--threads", o->threads, "LibTorch threads (default: LibTorch's)")->check(thread_count());
        app.add_option("--cache", o->cache, "mnist-fashion cache (scripts/get_mnist_fashion.sh)");
        app.add_option("--config", o->config,
                       "the env data set from a YAML config (configs/env.yaml; world and data "
                       "sections); --samples, --seed, --test-fraction override data.*")
            ->check(CLI::ExistingFile);
        app.add_option("--set", o->sets, "override a config key (with --config): --set world.objects.count=6");
        CommandAction a;
        a.usage_error = [o, &app] {
          return !o->config.empty() && app.count("--dataset")
                     ? std::string("generate-data: --config makes the env data set; drop --dataset")
                     : std::string();
        };
        a.out_folder = [o] { return o->out; };
        a.run = [o, &app] {
          if (o->threads) torch::set_num_threads(*o->threads);
          GenerateDataOptions g;
          g.dataset(o->dataset).out(o->out).config(o->config).sets(o->sets).cache_dir(o->cache);
          if (app.count("--samples")) g.samples(o->samples);
          if (app.count("--seed")) g.seed(static_cast<uint64_t>(o->seed));
          if (app.count("--test-fraction")) g.test_fraction(o->test_fraction);
          run_generate_data(g);
        };
        return a;
      }};
}

}  // namespace m2as::trainers::cli
