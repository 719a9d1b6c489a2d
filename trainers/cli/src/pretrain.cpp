// `m2as pretrain`: the M²VAE trained into a run folder (docs/design.md#m2vae).
#include <memory>

#include "commands.h"
#include "m2as/trainers/cli/options.h"
#include "m2as/trainers/vae/pretrain.h"

namespace m2as::trainers::cli {

Command pretrain_command() {
  return {"pretrain", "train the M2VAE (docs/design.md#m2vae) into a run folder", [](CLI::App& app) {
            auto o = std::make_shared<RunCommandOptions>();
            add_run_options(app, *o, "YAML config (configs/mog.yaml)", "--set train.epochs=5",
                            "continue from OUT/checkpoint.pt");
            CommandAction a;
            a.out_folder = [o] { return o->out; };
            a.run = [o] {
              Config c = o->load();
              run_pretrain(read_pretrain_config(c), o->out, o->folder());
            };
            return a;
          }};
}

}  // namespace m2as::trainers::cli
