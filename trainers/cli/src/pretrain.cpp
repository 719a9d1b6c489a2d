// `m2as pretrain`: the M²VAE trained into a run folder (docs/design.md#m2vae).
#include <memory>

#include "commands.h"
#include "m2as/trainers/cli/command.h"
#include "m2as/trainers/cli/options.h"
#include "m2as/trainers/vae/pretrain.h"

namespace m2as::trainers::cli {
namespace {

struct Options {
  std::string config, out;
  std::vector<std::string> sets;
  std::optional<int64_t> seed;
  std::optional<int> threads;
  bool resume = false, force = false;
};

}  // namespace

Command pretrain_command() {
  return {
      "pretrain", "train the M2VAE (docs/design.md#m2vae) into a run folder", [](CLI::App& app) {
        auto o = std::make_shared<Options>();
        app.add_option("--config", o->config, "YAML config (configs/mog.yaml)")->required()->check(CLI::ExistingFile);
        app.add_option("--out", o->out, "run folder")->required();
        app.add_option("--set", o->sets, "override a config key: --set train.epochs=5");
        app.add_option("--seed", o->seed, "seed (default: the config's)")->check(whole_number(0));
        app.add_option("--threads", o->threads, "LibTorch threads (default: the config's)")->check(thread_count());
        auto* resume = app.add_flag("--resume", o->resume, "continue from OUT/checkpoint.pt");
        app.add_flag("--force", o->force, "start over in a folder that holds a run (its run files are replaced)")
            ->excludes(resume);
        CommandAction a;
        a.out_folder = [o] { return o->out; };
        a.run = [o] {
          Config c = load_config(o->config, o->sets, o->seed, o->threads);
          const auto folder = RunFolderOptions().resume(o->resume).force(o->force).inputs({{"config", o->config}});
          run_pretrain(read_pretrain_config(c), o->out, folder);
        };
        return a;
      }};
}

}  // namespace m2as::trainers::cli
