// What a run folder promises (docs/design.md#run-folders): a command never overwrites another
// run by accident, a resumed run keeps its config, every folder records what produced it
// (run.json), and a command that fails leaves no empty folder behind.
#pragma once

#include <torch/arg.h>
#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace m2as::trainers {

/// One input of a run, recorded with its size and SHA-256 in run.json.
struct RunInput {
  /// What it is: "config", "vae", "checkpoint", "data/train.pt", …
  std::string role;
  std::string path;
};

/// How `pretrain` and `train` treat their run folder. Example:
/// `RunFolderOptions().resume(true).inputs({{"config", "configs/mog.yaml"}})`.
struct RunFolderOptions {
  /// Continue from OUT/checkpoint.pt (the config may change only in train_resume_keys() /
  /// pretrain_resume_keys()).
  TORCH_ARG(bool, resume) = false;
  /// Start over in a folder that holds a run: its run files are removed first.
  TORCH_ARG(bool, force) = false;
  /// Inputs to record besides the ones the command finds itself (the M²VAE, the data set).
  TORCH_ARG(std::vector<RunInput>, inputs) = std::vector<RunInput>{};
};

/// The files a run of `pretrain` or `train` writes into its folder (what --force removes).
const std::vector<std::string>& run_file_names();

/// Before any work: m2as::Error when `out_dir` already holds a run (checkpoint.pt or its
/// previous one; metrics of a run killed before its first checkpoint do not count) and neither
/// --resume nor --force is given, when it is a file, or when --resume finds no
/// checkpoint; `command` names the command in the message.
void check_run_folder(const std::string& out_dir, const RunFolderOptions& options, const std::string& command);

/// --force: removes run_file_names() from `out_dir` (nothing else in it), saying so on stderr;
/// m2as::Error, before removing anything, when one of them is one of the run's `inputs` (say
/// `--vae OUT/checkpoint.pt`).
void clear_run_folder(const std::string& out_dir, const std::vector<RunInput>& inputs = {});

/// The keys whose values differ between two resolved configs (YAML text), as
/// "key: old -> new" lines, in key order, leaving out keys matching `allowed` (exact keys, or
/// prefixes ending in '.'). A key present in one only shows "(absent)" for the other side.
std::vector<std::string> config_changes(const std::string& old_yaml, const std::string& new_yaml,
                                        const std::vector<std::string>& allowed);

/// --resume: m2as::Error listing config_changes() when the config differs from the checkpoint's
/// outside `allowed` (the length of the run, threads, how often to checkpoint…).
void check_resume_config(const std::string& checkpoint, const std::string& stored_yaml, const std::string& new_yaml,
                         const std::vector<std::string>& allowed);

/// The process's command line, as the `m2as` command received it (main() sets it; empty when
/// the library is called from other code).
void set_command_line(int argc, const char* const* argv);
const std::vector<std::string>& command_line();

/// SHA-256 of `bytes` as 64 lower-case hex digits (OpenSSL).
std::string sha256_hex(const std::string& bytes);
/// SHA-256 of a file; m2as::Error naming it when it cannot be read.
std::string sha256_file(const std::string& path);

/// What produced a run: {"m2as": {"version", "commit"}, "command": [...], "cwd", "host",
/// "started" (UTC, ISO 8601), "libtorch", "threads", "blas": {"library", "kind"},
/// "inputs": [{"role", "path", "bytes", "sha256"}]}.
nlohmann::json run_provenance(const std::vector<RunInput>& inputs, int threads);

/// Writes a run_provenance() record as OUT/run.json (atomically). A resumed run keeps the file's
/// first record and appends its own to its "resumes" list; another command writing into a folder
/// that a different command made (evaluate into a training run's folder) appends to "later".
void write_run_provenance(const std::string& out_dir, const nlohmann::json& record, bool resumed);
/// The same for a record made now.
void write_run_provenance(const std::string& out_dir, const std::vector<RunInput>& inputs, int threads, bool resumed);

/// Before the work: m2as::Error naming `option` when the output file `path` is a folder, or when
/// a file stands where one of its folders would be. With `create`, its missing folders are made
/// (the `m2as` command's NewFolderGuard removes them again if the command fails).
void check_output_file(const std::string& path, const std::string& option, bool create = false);

/// Removes the folder `path` (and the parents it made) at destruction unless dismiss() was
/// called, when this object found it missing and it is empty then: the `m2as` command wraps each
/// command in one, so that a command that fails leaves no empty folder behind.
class NewFolderGuard {
 public:
  explicit NewFolderGuard(const std::string& path);
  ~NewFolderGuard();
  NewFolderGuard(const NewFolderGuard&) = delete;
  NewFolderGuard& operator=(const NewFolderGuard&) = delete;
  void dismiss() { created_.clear(); }

 private:
  std::vector<std::string> created_;  // missing at construction, innermost first
};

}  // namespace m2as::trainers
