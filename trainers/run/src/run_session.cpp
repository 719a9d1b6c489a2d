// The shared lifecycle of `pretrain` and `train` (docs/design.md#run-folders, #reliability).
#include "m2as/trainers/run/run_session.h"

#include <fmt/format.h>
#include <torch/torch.h>

#include <filesystem>

#include "m2as/core/atomic_file.h"
#include "m2as/core/error.h"
#include "m2as/core/interrupt.h"

namespace m2as::trainers {

RunSession::RunSession(RunSessionOptions options)
    : options_(std::move(options)), start_(std::chrono::steady_clock::now()), units_start_(start_) {
  torch::set_num_threads(options_.threads());
  group_ = ProcessGroup::join(options_.distributed());
  // Before any work, on the main rank (the one that holds the folder), its verdict on every rank:
  // never over another run by accident.
  read_on_main(group_, [&] {
    check_run_folder(options_.out_dir(), options_.folder(), options_.command());
    return std::string();
  });
}

ResumeCheckpoint RunSession::pick_checkpoint(
    const std::function<void(const std::string& bytes, const std::string& name)>& parse) {
  return pick_resume_checkpoint(group_, path(RunFile::kCheckpoint), parse);
}

void RunSession::check_resumed_config(const ResumeCheckpoint& picked, const std::string& stored_yaml,
                                      const std::string& resolved_yaml) const {
  check_resume_config(picked.path, stored_yaml, resolved_yaml, options_.resume_keys());
}

void RunSession::commit(const std::vector<RunInput>& inputs, const std::string& resolved_yaml,
                        const std::vector<std::string>& header, int64_t resumed_at) {
  const std::string checkpoint = path(RunFile::kCheckpoint), metrics = path(RunFile::kMetrics);
  // The inputs are hashed first, so that --force can neither remove nor change them.
  if (is_main()) {
    auto all = options_.folder().inputs();
    all.insert(all.end(), inputs.begin(), inputs.end());
    provenance_ = run_provenance(all, options_.threads());
    if (options_.folder().force()) clear_run_folder(options_.out_dir(), all);
  }
  group_.set_failure_note(
      fmt::format("the last good checkpoint {} is kept; start every rank again with --resume", checkpoint));
  if (!is_main()) return;
  make_run_folder(options_.out_dir());
  if (resuming()) keep_csv_rows_up_to(metrics, resumed_at);  // rows the checkpoint has seen
  metrics_.emplace(metrics, header, resuming() && std::filesystem::exists(metrics));
  // After the metrics file opened: a resume it refuses (another header) leaves these as they were.
  write_file_atomic(path(RunFile::kConfig), resolved_yaml);
  write_run_provenance(options_.out_dir(), provenance_, resuming());
}

void RunSession::begin_units() {
  units_start_ = std::chrono::steady_clock::now();
  if (is_main()) progress_.emplace(options_.command(), options_.total(), options_.unit(), options_.item());
}

void RunSession::log(const CsvRow& row) {
  if (metrics_) metrics_->write_row(row);
}

void RunSession::progress(int64_t done, int64_t items, const std::vector<std::pair<std::string, double>>& fields) {
  if (progress_) progress_->update(done, items, fields);
}

void RunSession::end_unit(int64_t done, bool due, const std::function<void()>& save) {
  if (due) save();
  // SIGINT / SIGTERM: stop here, with a checkpoint of this unit (core/interrupt.h).
  const int sig = agreed_interrupt(group_);
  if (sig == 0 || done >= options_.total()) return;
  if (!due) save();
  const auto& unit = options_.unit();
  throw Interrupted(sig, fmt::format("{}: stopped by {} after {} {} of {}; {} holds that {}: run the same command "
                                     "with --resume (not --force) to continue",
                                     options_.command(), signal_name(sig), unit, done, options_.total(),
                                     path(RunFile::kCheckpoint), unit));
}

void RunSession::write_summary(const nlohmann::json& summary) const {
  if (is_main()) write_file_atomic(path(RunFile::kSummary), summary.dump(2) + "\n");
}

}  // namespace m2as::trainers
