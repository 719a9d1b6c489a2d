// The option kinds the `m2as` commands share (docs/design.md#interfaces): numbers checked in words
// before any work, the --threads range, and a config file with its --set / --seed / --threads
// overrides.
#pragma once

#include <CLI/CLI.hpp>

#include <cstdint>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "m2as/trainers/run/config.h"
#include "m2as/trainers/run/run_folder.h"

namespace m2as::trainers::cli {

/// A whole number in [lo, hi], with a message that says so in words (CLI11's own prints the
/// limits of the type, 300 digits for a double).
CLI::Validator whole_number(int64_t lo, int64_t hi = std::numeric_limits<int64_t>::max());
/// A number in [lo, hi] (in (lo, hi] when `open_low`), in words.
CLI::Validator real_number(double lo, double hi, bool open_low);
/// --threads: LibTorch threads, 1 to 256.
CLI::Validator thread_count();

/// The options of a command that trains into a run folder (pretrain, train): --config, --out,
/// --set, --seed, --threads, --resume | --force.
struct RunCommandOptions {
  std::string config, out;
  std::vector<std::string> sets;
  std::optional<int64_t> seed;
  std::optional<int> threads;
  bool resume = false, force = false;

  /// Its config file with the command line's overrides (load_config).
  Config load() const;
  /// --resume, --force and the config file as the run's first input.
  RunFolderOptions folder() const;
};
/// Adds RunCommandOptions' options to `app`: `config_help` names the config it takes,
/// `set_example` shows a --set, `resume_help` says what --resume continues from, and
/// `after_config` adds the command's own options after --config (where --help lists them).
void add_run_options(CLI::App& app, RunCommandOptions& o, const std::string& config_help,
                     const std::string& set_example, const std::string& resume_help,
                     const std::function<void(CLI::App&)>& after_config = {});

/// Loads a config file and applies --set / --seed / --threads overrides (in that order).
Config load_config(const std::string& path, const std::vector<std::string>& sets, const std::optional<int64_t>& seed,
                   const std::optional<int>& threads);

/// The folder of an output file (what its command creates), "" for a file in the working folder.
std::string parent_folder(const std::string& file);

}  // namespace m2as::trainers::cli
