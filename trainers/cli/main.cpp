// The `m2as` command (docs/design.md#interfaces): its sub-commands are the table of
// trainers/cli/command.h, one file each in trainers/cli/src.
#include "m2as/core/interrupt.h"
#include "m2as/core/memory.h"
#include "m2as/trainers/cli/command.h"
#include "m2as/trainers/run/provenance.h"

int main(int argc, char** argv) {
  m2as::keep_freed_memory();                     // tensors of a step are reused, not faulted in again (core/memory.h)
  m2as::install_interrupt_handlers();            // SIGINT / SIGTERM: checkpoint and stop (core/interrupt.h)
  m2as::trainers::set_command_line(argc, argv);  // recorded in every run folder's run.json
  return m2as::trainers::cli::run_command_line(argc, argv);
}
