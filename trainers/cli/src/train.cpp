// `m2as train`: the multi-headed DQN on the perceived environment (docs/design.md#perceived-environment, #dqn).
#include <memory>

#include "commands.h"
#include "m2as/trainers/cli/options.h"
#include "m2as/trainers/rl/rl_config.h"
#include "m2as/trainers/rl/train.h"

namespace m2as::trainers::cli {

Command train_command() {
  return {"train",
          "train the multi-headed DQN on the perceived environment (docs/design.md#perceived-environment, #dqn)",
          [](CLI::App& app) {
            auto o = std::make_shared<RunCommandOptions>();
            auto vae = std::make_shared<std::string>();
            add_run_options(app, *o, "YAML config (configs/active_sensing.yaml)", "--set train.rounds=50",
                            "continue from OUT/checkpoint.pt (its M2VAE)", [vae](CLI::App& a) {
                              a.add_option("--vae", *vae,
                                           "REQUIRED unless --resume: checkpoint.pt of `m2as pretrain` on the env data "
                                           "set (runs/default/vae-env)");
                            });
            CommandAction a;
            a.usage_error = [o, vae] {
              return !o->resume && vae->empty()
                         ? std::string(
                               "train: --vae is required (the M2VAE of `m2as pretrain`), unless --resume "
                               "continues a run")
                         : std::string();
            };
            a.out_folder = [o] { return o->out; };
            a.run = [o, vae] {
              Config c = o->load();
              run_train(read_rl_config(c), *vae, o->out, o->folder());
            };
            return a;
          }};
}

}  // namespace m2as::trainers::cli
