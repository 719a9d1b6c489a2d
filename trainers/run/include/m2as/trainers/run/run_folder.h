// What a run folder promises (docs/design.md#run-folders): its files have one name each, a command
// never overwrites another run by accident, a resumed run keeps its config, and a command that
// fails leaves no empty folder behind.
#pragma once

#include <torch/arg.h>

#include <string>
#include <vector>

#include "m2as/trainers/run/provenance.h"

namespace m2as::trainers {

/// The files `pretrain` and `train` write into their run folder (docs/run_folders.md#files);
/// run_file_name() is the one place their names are spelled.
enum class RunFile {
  kCheckpoint,          ///< checkpoint.pt: the last checkpoint
  kPreviousCheckpoint,  ///< checkpoint.previous.pt: the one before it (docs/design.md#reliability)
  kDamagedCheckpoint,   ///< checkpoint.damaged.pt: a latest that --resume could not read
  kBestCheckpoint,      ///< checkpoint.best.pt: train's best greedy evaluation (no replay)
  kMetrics,             ///< metrics.csv: one row per epoch or round
  kSummary,             ///< summary.json
  kConfig,              ///< config.yaml: the resolved config
  kProvenance,          ///< run.json: what produced the folder (trainers/run/provenance.h)
  kPolicy,              ///< policy.pt: train's TorchScript policy
  kLatentPlot,          ///< latent.png (pretrain)
  kLossPlot,            ///< loss.png
  kReturnPlot,          ///< return.png (train)
  kEvaluationPlot,      ///< evaluation.png (train)
};

/// Its file name, e.g. "checkpoint.pt".
const char* run_file_name(RunFile file);
/// out_dir/run_file_name(file).
std::string run_file(const std::string& out_dir, RunFile file);
/// Every RunFile's name: what --force removes.
const std::vector<std::string>& run_file_names();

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

/// Before any work: m2as::Error when `out_dir` already holds a run (checkpoint.pt or its
/// previous one; metrics of a run killed before its first checkpoint do not count) and neither
/// --resume nor --force is given, when it is a file, or when --resume finds no
/// checkpoint; `command` names the command in the message.
void check_run_folder(const std::string& out_dir, const RunFolderOptions& options, const std::string& command);

/// --force: removes run_file_names() from `out_dir` (nothing else in it), saying so on stderr;
/// m2as::Error, before removing anything, when one of them is one of the run's `inputs` (say
/// `--vae OUT/checkpoint.pt`).
void clear_run_folder(const std::string& out_dir, const std::vector<RunInput>& inputs = {});

/// Makes the folder `dir` and its parents (m2as::Error naming it when it cannot, or when a file
/// stands there): the output folder of a command that is not a run (generate-data, evaluate).
void make_folder(const std::string& dir);

/// Makes the run folder (m2as::Error naming it when it cannot) and removes the temporary files
/// that a killed writer left in it (core/atomic_file.h).
void make_run_folder(const std::string& out_dir);

/// The keys whose values differ between two resolved configs (YAML text), as
/// "key: old -> new" lines, in key order, leaving out keys matching `allowed` (exact keys, or
/// prefixes ending in '.'). A key present in one only shows "(absent)" for the other side.
std::vector<std::string> config_changes(const std::string& old_yaml, const std::string& new_yaml,
                                        const std::vector<std::string>& allowed);

/// --resume: m2as::Error listing config_changes() when the config differs from the checkpoint's
/// outside `allowed` (the length of the run, threads, how often to checkpoint…).
void check_resume_config(const std::string& checkpoint, const std::string& stored_yaml, const std::string& new_yaml,
                         const std::vector<std::string>& allowed);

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
