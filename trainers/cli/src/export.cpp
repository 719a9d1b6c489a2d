// `m2as export vae` and `m2as export policy`: TorchScript exports (docs/design.md#interfaces).
#include <memory>

#include "commands.h"
#include "m2as/trainers/cli/command.h"
#include "m2as/trainers/cli/options.h"
#include "m2as/trainers/rl/policy_export.h"
#include "m2as/trainers/run/run_folder.h"
#include "m2as/trainers/vae/vae_export.h"

namespace m2as::trainers::cli {
namespace {

struct Options {
  std::string checkpoint, out;
};

// --checkpoint FILE --out FILE, then `run` them; --out's missing folders are made.
Command export_command(const std::string& name, const std::string& help, const std::string& checkpoint_help,
                       void (*run)(const std::string&, const std::string&)) {
  return {name, help, [checkpoint_help, run](CLI::App& app) {
            auto o = std::make_shared<Options>();
            app.add_option("--checkpoint", o->checkpoint, checkpoint_help)->required();
            app.add_option("--out", o->out, "output .pt")->required();
            CommandAction a;
            a.out_folder = [o] { return parent_folder(o->out); };
            a.run = [o, run] {
              check_output_file(o->out, "--out", /*create=*/true);
              run(o->checkpoint, o->out);
            };
            return a;
          }};
}

}  // namespace

Command export_commands() {
  Command exp{"export", "TorchScript exports", nullptr};
  exp.subcommands.push_back(export_command("vae", "export a pretrained M2VAE checkpoint",
                                           "checkpoint.pt of `m2as pretrain`", run_export_vae));
  exp.subcommands.push_back(export_command("policy", "export a trained multi-headed DQN (forward, act)",
                                           "checkpoint.pt of `m2as train`", run_export_policy));
  return exp;
}

}  // namespace m2as::trainers::cli
