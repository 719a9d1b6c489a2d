// The lifecycle every training command shares (docs/design.md#run-folders, #reliability): open
// (threads, the process group, the folder checked on the main rank) -> resume (the checkpoint
// picked, its config checked) -> commit (the inputs hashed, --force, the folder made,
// config.yaml, run.json, metrics.csv opened) -> after every epoch or round (its row, the progress
// line, the checkpoint when due, a SIGINT / SIGTERM stop with a checkpoint) -> summary.json.
#pragma once

#include <torch/arg.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "m2as/trainers/run/checkpoint_file.h"
#include "m2as/trainers/run/metrics_log.h"
#include "m2as/trainers/run/process_group.h"
#include "m2as/trainers/run/progress.h"
#include "m2as/trainers/run/run_folder.h"

namespace m2as::trainers {

/// What a RunSession runs. Example:
/// `RunSessionOptions("train", "runs/rl").unit("round").total(200).threads(2).resume_keys(train_resume_keys())`.
struct RunSessionOptions {
  RunSessionOptions(std::string command, std::string out_dir)
      : command_(std::move(command)), out_dir_(std::move(out_dir)) {}
  /// The command's name in messages ("pretrain", "train").
  TORCH_ARG(std::string, command);
  /// The run folder.
  TORCH_ARG(std::string, out_dir);
  /// --resume, --force and the inputs the command line names.
  TORCH_ARG(RunFolderOptions, folder);
  /// LibTorch threads (set at open).
  TORCH_ARG(int, threads) = 1;
  /// The process group's rendezvous and collectives.
  TORCH_ARG(DistributedOptions, distributed);
  /// The config keys a --resume may change (config_changes' `allowed`).
  TORCH_ARG(std::vector<std::string>, resume_keys) = std::vector<std::string>{};
  /// What one step of the run is called ("epoch", "round"), how many there are, and what the
  /// progress line's rate counts ("samples", "steps").
  TORCH_ARG(std::string, unit) = "epoch";
  TORCH_ARG(int64_t, total) = 1;
  TORCH_ARG(std::string, item) = "items";
};

/// One run of a training command, from its folder check to its summary. Every rank of a
/// distributed run holds one; only the main rank writes the folder.
class RunSession {
 public:
  /// Sets the threads, joins the process group the environment describes and checks the run
  /// folder on the main rank (check_run_folder), its verdict on every rank: nothing has been
  /// read or written yet.
  explicit RunSession(RunSessionOptions options);

  const RunSessionOptions& options() const { return options_; }
  ProcessGroup& group() { return group_; }
  bool is_main() const { return group_.is_main(); }
  bool resuming() const { return options_.folder().resume(); }
  /// OUT/name of one of the run's files.
  std::string path(RunFile file) const { return run_file(options_.out_dir(), file); }
  /// Seconds since the session opened, and since begin_units().
  double seconds() const { return seconds_since(start_); }
  double unit_seconds() const { return seconds_since(units_start_); }

  /// --resume: the checkpoint to continue from, the latest or the previous one when the latest
  /// does not `parse` (pick_resume_checkpoint), picked by the main rank and broadcast.
  ResumeCheckpoint pick_checkpoint(const std::function<void(const std::string& bytes, const std::string& name)>& parse);
  /// --resume: m2as::Error when the config differs from `stored_yaml` (the picked checkpoint's)
  /// outside the resume keys (check_resume_config).
  void check_resumed_config(const ResumeCheckpoint& picked, const std::string& stored_yaml,
                            const std::string& resolved_yaml) const;

  /// Once every input has been read and checked (a refused command writes nothing): hashes the
  /// command line's inputs and `inputs` (the M²VAE, the data set), removes the old run's files
  /// under --force (never an input), makes the folder, drops the rows of metrics.csv after
  /// `resumed_at` (the unit the checkpoint holds; 0 for a new run) and opens it with `header`,
  /// then writes config.yaml and run.json. From now on every failure of the process group names
  /// the checkpoint kept and how to resume.
  void commit(const std::vector<RunInput>& inputs, const std::string& resolved_yaml,
              const std::vector<std::string>& header, int64_t resumed_at);

  /// Right before the first epoch or round: the progress line's clock (its rate and ETA) and
  /// unit_seconds() start now, after the set-up that follows commit (the baselines' evaluation).
  void begin_units();
  /// The row of a finished epoch or round into metrics.csv (main rank; a no-op elsewhere).
  void log(const CsvRow& row);
  /// Its progress line on stderr (main rank): `items` done since the last line, and `fields`.
  void progress(int64_t done, int64_t items, const std::vector<std::pair<std::string, double>>& fields);
  /// After unit `done` (of options().total()): `save` when `due` (called on every rank; it
  /// writes on the main rank), and when any rank received SIGINT / SIGTERM before the last unit,
  /// `save` (if not done already) then core/interrupt.h's Interrupted, saying how to resume.
  void end_unit(int64_t done, bool due, const std::function<void()>& save);

  /// OUT/summary.json (main rank).
  void write_summary(const nlohmann::json& summary) const;

 private:
  RunSessionOptions options_;
  ProcessGroup group_;
  std::chrono::steady_clock::time_point start_, units_start_;
  nlohmann::json provenance_;
  std::optional<CsvWriter> metrics_;
  std::optional<Progress> progress_;
};

}  // namespace m2as::trainers
