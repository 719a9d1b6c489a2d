// The sub-commands of `m2as`, one factory per file of trainers/cli/src (command_table() lists them).
#pragma once

#include "m2as/trainers/cli/command.h"

namespace m2as::trainers::cli {

Command doctor_command();
Command generate_data_command();
Command render_world_command();
Command pretrain_command();
Command export_commands();  ///< export vae, export policy
Command train_command();
Command evaluate_command();
Command experiment_command();
Command compare_command();
Command render_episode_command();

}  // namespace m2as::trainers::cli
