// Interrupts of long commands (docs/design.md#reliability): SIGINT and SIGTERM ask a trainer to
// stop at its next safe point (the end of an epoch or a round), write its checkpoint and exit
// with a message saying how to resume; a second signal stops the process at once.
#pragma once

#include <string>

#include "m2as/core/error.h"

namespace m2as {

/// Installs the handlers of SIGINT and SIGTERM (each resets itself to the default, so the next
/// one ends the process), and ignores SIGXFSZ so that a write past a file-size limit fails with
/// an error (EFBIG) that names the file instead of killing the process.
void install_interrupt_handlers();

/// The signal that asked to stop, or 0.
int interrupt_signal();

/// Thrown by a command that stopped on request after saving its state; `m2as` prints the message
/// and exits with 128 + signal, as a shell reports a process ended by that signal.
class Interrupted : public Error {
 public:
  Interrupted(int signal, const std::string& what) : Error(what), signal_(signal) {}
  int signal() const { return signal_; }

 private:
  int signal_;
};

/// "SIGINT", "SIGTERM" or "signal N".
std::string signal_name(int signal);

}  // namespace m2as
