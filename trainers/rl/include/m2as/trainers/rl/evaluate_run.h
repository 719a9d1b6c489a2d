// `m2as evaluate`: the learnt policy against the baselines (docs/design.md#evaluation) on the
// checkpoint's evaluation seeds, never used in training.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace m2as::trainers {

/// Plays `policies` (names of agents/policy_registry.h) for `episodes` episodes each (0: the
/// config's evaluate.episodes); writes out_dir/evaluation.json and out_dir/evaluation.md and
/// returns the table. With `decisions_out`, every decision of `dqn` is written there as a data
/// set (PolicyEvaluation's DecisionRecorder). Every name and path is checked before any episode.
/// `sets` override the checkpoint's world.*, env.* and evaluate.* keys (RLCheckpoint::restore).
/// With two policies or more, every other policy is compared with `reference` on the same
/// episodes (paired bootstrap intervals, in both files; default_reference when empty).
std::string run_evaluate(const std::string& checkpoint, const std::vector<std::string>& policies, int64_t episodes,
                         const std::string& out_dir, const std::string& decisions_out = "",
                         const std::vector<std::string>& sets = {}, const std::string& reference = "");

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
