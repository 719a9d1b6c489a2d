// `m2as train`: the multi-headed DQN meta-agent (docs/design.md#dqn) learning active sensing on
// the perceived environment (docs/design.md#perceived-environment), with a quick greedy evaluation
// on seeds never used in training every few rounds.
#pragma once

#include <string>

#include "m2as/trainers/rl_config.h"

namespace m2as::trainers {

/// Trains into `out_dir`: config.yaml, metrics.csv, return.png, loss.png, evaluation.png,
/// checkpoint.pt (agent, replay, M²VAE, classifiers, round, config; written atomically) and
/// policy.pt (TorchScript). `vae_checkpoint` is the M²VAE of `m2as pretrain` (not needed with
/// `resume`). With `resume`, continues from out_dir/checkpoint.pt with the same numbers as an
/// uninterrupted run of the same seed and threads.
void run_train(const RLConfig& config, const std::string& vae_checkpoint, const std::string& out_dir, bool resume);

}  // namespace m2as::trainers
