// The `m2as` command (docs/design.md#interfaces): one table of sub-commands, each defined in a
// file of its own (trainers/cli/src/<command>.cpp) by its options and what it runs, and the one
// place that turns exceptions into messages and exit statuses.
#pragma once

#include <CLI/CLI.hpp>

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace m2as::trainers::cli {

/// Exit statuses of every command (docs/commands.md#exit-status): 0 done, 1 a run error (a file, a key
/// or a value found wrong while running), 2 a usage error (the command line itself), 128 + N
/// stopped by signal N after writing a checkpoint.
inline constexpr int kExitRunError = 1;
inline constexpr int kExitUsageError = 2;

/// What a parsed command does.
struct CommandAction {
  /// A usage error the parser cannot see (an option needed unless another is given): its message,
  /// or "" when there is none. Asked before the work.
  std::function<std::string()> usage_error = [] { return std::string(); };
  /// The folder the command writes into: removed again when the command fails before writing in
  /// it (NewFolderGuard); "" for none.
  std::function<std::string()> out_folder = [] { return std::string(); };
  /// The work.
  std::function<void()> run;
};

/// One sub-command: its name, its line of help, and `define`, which adds its options to its
/// CLI11 sub-command and returns what it does once they are parsed. A command with
/// `subcommands` (export vae, export policy) has no action of its own.
struct Command {
  std::string name;
  std::string help;
  std::function<CommandAction(CLI::App& app)> define;
  std::vector<Command> subcommands = {};
};

/// Every sub-command of `m2as`, in the order `m2as --help` lists them.
const std::vector<Command>& command_table();

/// A command line parsed against the table: the action of the command it names (and that
/// command's name, "export policy" for a nested one), or the exit status when parsing ended it
/// (help, version, a usage error: then the output is printed already).
struct ParsedCommandLine {
  std::shared_ptr<CLI::App> app;  ///< the parser, which holds the options the action reads
  std::string command;
  std::optional<CommandAction> action;
  int status = 0;
};
ParsedCommandLine parse_command_line(int argc, char** argv);

/// The whole `m2as` command: parse, check, run; returns the exit status.
int run_command_line(int argc, char** argv);

/// The sub-command of `app` nearest to `word` (a prefix, or within a few edits), when it is
/// near enough to be a typo.
std::optional<std::string> nearest_subcommand(const CLI::App& app, const std::string& word);

}  // namespace m2as::trainers::cli
