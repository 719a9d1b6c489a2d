// `m2as train`: the multi-headed DQN meta-agent (docs/design.md#dqn) learning active sensing on
// the perceived environment (docs/design.md#perceived-environment), with a quick greedy evaluation
// on seeds never used in training every few rounds.
#pragma once

#include <functional>
#include <string>

#include "m2as/trainers/rl/rl_checkpoint.h"
#include "m2as/trainers/rl/rl_config.h"
#include "m2as/trainers/run/run_folder.h"

namespace m2as::trainers {

/// A run before training: `config` and the M²VAE of `vae_checkpoint` (m2as::Error naming the file when it does not
/// fit the config's world), with the class belief and the joint classifier fit on its pretraining data
/// (docs/design.md#class-belief), and no agent: what `m2as train` starts from and the Python module's environments
/// are made of. `after_model` runs once the M²VAE is made (training seeds its agent's weights there).
TrainedRun untrained_run(const RLConfig& config, const std::string& vae_checkpoint,
                         const std::function<void()>& after_model = {});
/// Trains into `out_dir`: config.yaml, metrics.csv, return.png, loss.png, evaluation.png,
/// checkpoint.pt (agent, replay, M²VAE, classifiers, round, config; written atomically) and
/// policy.pt (TorchScript). `vae_checkpoint` is the M²VAE of `m2as pretrain` (not needed with
/// `resume`). With `resume`, continues from out_dir/checkpoint.pt with the same numbers as an
/// uninterrupted run of the same seed and threads; the config may then change only in
/// train_resume_keys(). A folder that holds a run is refused without `resume` or `force`
/// (trainers/run/run_folder.h). Beside the last checkpoint, checkpoint.best.pt (without the replay)
/// holds the round of the best greedy evaluation return; run.json records what produced the run.
void run_train(const RLConfig& config, const std::string& vae_checkpoint, const std::string& out_dir,
               const RunFolderOptions& folder);
inline void run_train(const RLConfig& config, const std::string& vae_checkpoint, const std::string& out_dir,
                      bool resume) {
  run_train(config, vae_checkpoint, out_dir, RunFolderOptions().resume(resume));
}
/// The keys a --resume may change: threads, train.rounds, train.eval_every,
/// train.checkpoint_every and distributed.*.
const std::vector<std::string>& train_resume_keys();

}  // namespace m2as::trainers
