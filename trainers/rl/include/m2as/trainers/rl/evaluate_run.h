// `m2as evaluate`: the learnt policy against the baselines (docs/design.md#evaluation) on the
// checkpoint's evaluation seeds, never used in training.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "m2as/agents/policy.h"
#include "m2as/trainers/rl/rl_config.h"

namespace m2as::trainers {

/// Plays `policies` (names of agents/policy_registry.h) for `episodes` episodes each (0: the
/// config's evaluate.episodes); writes out_dir/evaluation.json and out_dir/evaluation.md and
/// returns the table. With `decisions_out`, every decision of `dqn` is written there as a data
/// set (PolicyEvaluation's DecisionRecorder). Every name and path is checked before any episode.
/// `sets` override the checkpoint's world.*, env.* and evaluate.* keys (RLCheckpoint::restore).
/// With two policies or more, every other policy is compared with `reference` on the same
/// episodes (paired bootstrap intervals, in both files; default_reference when empty).
/// `extra` are policies of the caller's (borrowed; e.g. the Python module's), played after the named ones on the same
/// episodes under their own name().
std::string run_evaluate(const std::string& checkpoint, const std::vector<std::string>& policies, int64_t episodes,
                         const std::string& out_dir, const std::string& decisions_out = "",
                         const std::vector<std::string>& sets = {}, const std::string& reference = "",
                         const std::vector<agents::Policy*>& extra = {});
/// run_evaluate for policies without a trained run: `config`'s world, environment and evaluation on the M²VAE of
/// `vae_checkpoint`, with the class belief fit on its pretraining data (untrained_run); the same files (evaluation.json
/// names the M²VAE and holds the config). `dqn` is refused (it needs a checkpoint).
std::string run_evaluate_untrained(const RLConfig& config, const std::string& vae_checkpoint,
                                   const std::vector<std::string>& policies, const std::vector<agents::Policy*>& extra,
                                   int64_t episodes, const std::string& out_dir, const std::string& reference = "");

/// `m2as compare` (docs/design.md#metrics): `reference` against every other policy over several
/// evaluation folders of `m2as evaluate` (runs: e.g. training seeds × M²VAEs, each on the same
/// episodes), the paired differences with two-stage bootstrap intervals (runs, then episodes), and
/// each policy's mean over runs ± their sd; written to out_dir as comparison.json and
/// comparison.md. `others` adds, per name, the reference policy of other evaluation folders, one
/// per run in the same order (e.g. the learnt team of a control setting on the same episodes),
/// under that name. Returns the Markdown.
std::string run_compare(const std::vector<std::string>& evaluations, const std::string& reference,
                        const std::string& out_dir,
                        const std::vector<std::pair<std::string, std::vector<std::string>>>& others = {});

/// The reference of the paired differences: `dqn` when it is among `policies`, else the first.
std::string default_reference(const std::vector<std::string>& policies);

}  // namespace m2as::trainers
