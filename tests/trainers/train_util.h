// The small RL setting of the training tests: a tiny env data set and M²VAE checkpoint for
// `m2as train --vae`, a small config, and metrics.csv read back.
#pragma once

#include <torch/torch.h>

#include <filesystem>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "m2as/data/dataset.h"
#include "m2as/envs/perceived/env_data.h"
#include "m2as/trainers/rl/rl_config.h"
#include "m2as/trainers/run/config.h"
#include "m2as/trainers/vae/vae_checkpoint.h"
#include "test_util.h"

namespace m2as::testing {

inline const char* kWorld = "world: {objects: {count: 4}, generator: {width: 5, height: 5}}\n";

/// A small env data set and an (untrained, tiny) M²VAE checkpoint whose config names it: what
/// `m2as train --vae` needs (the classifier is fit on that data). Made once per process.
struct TinyVae {
  std::string path;
  std::filesystem::path data_dir;
};

inline const TinyVae& tiny_vae() {
  static const TinyVae ck = [] {
    const auto dir = fresh_dir("train_vae");
    trainers::Config wc = trainers::Config::parse(kWorld, "world.yaml");
    auto world = trainers::read_rl_config(wc).env.world();
    auto [train, test] = envs::make_env_dataset(world, envs::EnvDataOptions().samples(400).worlds(10).seed(3));
    std::filesystem::create_directories(dir / "data");
    data::save_dataset(train, (dir / "data" / "train.pt").string());
    data::save_dataset(test, (dir / "data" / "test.pt").string());
    torch::manual_seed(4);
    torch_modules::M2VAE vae(torch_modules::M2VAEOptions({{"camera", 96}, {"lidar", 64}, {"proximity", 64}})
                                 .trunk_hidden({16})
                                 .fusion_hidden({8})
                                 .decoder_hidden({16}));
    torch::optim::Adam opt(vae->parameters());
    auto gen = at::make_generator<at::CPUGeneratorImpl>(1);
    const std::string path = (dir / "vae.pt").string();
    trainers::save_vae_checkpoint(path, vae, opt, gen, 0,
                                  "data: {dataset: env, dir: " + (dir / "data").string() + "}\n");
    return TinyVae{path, dir / "data"};
  }();
  return ck;
}

inline std::string small_rl_yaml(const std::string& extra = "") {
  return std::string("seed: 2\nthreads: 1\n") + kWorld +
         "env: {num_envs: 8, oracle_samples: 4}\n"
         "agent: {trunk_hidden: [32, 32], head_hidden: [16], target_update_every: 100,"
         " epsilon: {start: 1.0, end: 0.05, steps: 2000}}\n"
         "replay: {capacity: 5000}\n"
         "train: {rounds: 4, learning_starts: 64, eval_every: 2, eval_episodes: 8, checkpoint_every: 2}\n"
         "evaluate: {episodes: 24, num_envs: 8}\n" +
         extra;
}

inline trainers::Config small_rl(const std::string& extra = "") {
  return trainers::Config::parse(small_rl_yaml(extra), "small_rl.yaml");
}

// The rows of a metrics.csv, column name -> value (empty cells absent).
inline std::vector<std::map<std::string, double>> csv_rows(const std::string& csv) {
  std::istringstream lines(csv);
  std::string line, cell;
  std::vector<std::string> names;
  std::getline(lines, line);
  for (std::istringstream head(line); std::getline(head, cell, ',');) names.push_back(cell);
  std::vector<std::map<std::string, double>> rows;
  while (std::getline(lines, line)) {
    std::map<std::string, double> row;
    std::istringstream cells(line);
    for (size_t i = 0; std::getline(cells, cell, ','); ++i)
      if (!cell.empty() && i < names.size()) row[names[i]] = std::stod(cell);
    rows.push_back(row);
  }
  return rows;
}

}  // namespace m2as::testing
