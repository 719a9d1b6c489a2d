// The table of `m2as` sub-commands (docs/design.md#interfaces): a new command is one file in
// trainers/cli/src (listed in trainers/CMakeLists.txt), its factory in commands.h and one line here.
#include "commands.h"

namespace m2as::trainers::cli {

const std::vector<Command>& command_table() {
  static const std::vector<Command> table{
      doctor_command(), generate_data_command(), render_world_command(), pretrain_command(), export_commands(),
      train_command(),  evaluate_command(),      experiment_command(),   compare_command(),  render_episode_command()};
  return table;
}

}  // namespace m2as::trainers::cli
