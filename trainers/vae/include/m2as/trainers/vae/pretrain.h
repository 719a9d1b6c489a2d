// `m2as pretrain`: trains the M²VAE of docs/design.md#m2vae on a data set and fills a run folder with the
// resolved config, metrics.csv, checkpoint.pt, latent.png, loss.png and summary.json.
#pragma once

#include <string>
#include <vector>

#include "m2as/trainers/run/run_folder.h"
#include "m2as/trainers/vae/pretrain_config.h"

namespace m2as::trainers {

/// Trains into `out_dir` (created if missing). With `resume`, continues from
/// `out_dir/checkpoint.pt` up to config.epochs: same seed and threads give the same numbers as
/// an uninterrupted run. NaN / Inf in the loss stops training with an m2as::Error and keeps
/// the last good checkpoint. A folder that holds a run is refused without `resume` or `force`,
/// and a resume may change the config only in pretrain_resume_keys() (trainers/run/run_folder.h).
void run_pretrain(const PretrainConfig& config, const std::string& out_dir, const RunFolderOptions& folder);
inline void run_pretrain(const PretrainConfig& config, const std::string& out_dir, bool resume) {
  run_pretrain(config, out_dir, RunFolderOptions().resume(resume));
}
/// The keys a --resume may change: threads, train.epochs, train.max_seconds,
/// train.checkpoint_every and distributed.*.
const std::vector<std::string>& pretrain_resume_keys();

}  // namespace m2as::trainers
