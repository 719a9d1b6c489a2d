// `m2as train`: the multi-headed DQN on the perceived environment (docs/design.md#perceived-environment, #dqn).
#include <memory>

#include "commands.h"
#include "m2as/trainers/cli/command.h"
#include "m2as/trainers/cli/options.h"
#include "m2as/trainers/rl/rl_config.h"
#include "m2as/trainers/rl/train.h"

namespace m2as::trainers::cli {
namespace {

struct Options {
  std::string config, vae, out;
  std::vector<std::string> sets;
  std::optional<int64_t> seed;
  std::optional<int> threads;
  bool resume = false, force = false;
};

}  // namespace

Command train_command() {
  return {
      "train", "train the multi-headed DQN on the perceived environment (docs/design.md#perceived-environment, #dqn)",
      [](CLI::App& app) {
        auto o = std::make_shared<Options>();
        app.add_option("--config", o->config, "YAML config (configs/active_sensing.yaml)")
            ->required()
            ->check(CLI::ExistingFile);
        app.add_option(
            "--vae", o->vae,
            "REQUIRED unless --resume: checkpoint.pt of `m2as pretrain` on the env data set (runs/default/vae-env)");
        app.add_option("--out", o->out, "run folder")->required();
        app.add_option("--set", o->sets, "override a config key: --set train.rounds=50");
        app.add_option("--seed", o->seed, "seed (default: the config's)")->check(whole_number(0));
        app.add_option("--threads", o->threads, "LibTorch threads (default: the config's)")->check(thread_count());
        auto* resume = app.add_flag("--resume", o->resume, "continue from OUT/checkpoint.pt (its M2VAE)");
        app.add_flag("--force", o->force, "start over in a folder that holds a run (its run files are replaced)")
            ->excludes(resume);
        CommandAction a;
        a.usage_error = [o] {
          return !o->resume && o->vae.empty()
                     ? std::string(
                           "train: --vae is required (the M2VAE of `m2as pretrain`), unless --resume "
                           "continues a run")
                     : std::string();
        };
        a.out_folder = [o] { return o->out; };
        a.run = [o] {
          Config c = load_config(o->config, o->sets, o->seed, o->threads);
          const auto folder = RunFolderOptions().resume(o->resume).force(o->force).inputs({{"config", o->config}});
          run_train(read_rl_config(c), o->vae, o->out, folder);
        };
        return a;
      }};
}

}  // namespace m2as::trainers::cli
