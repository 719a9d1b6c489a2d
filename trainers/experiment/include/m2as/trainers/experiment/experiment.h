// `m2as experiment` (docs/active_sensing.md#experiments): a grid of training settings × seeds, each trained and
// evaluated into its own run folder (finished runs are skipped, so an interrupted experiment
// resumes), then one report over seeds: summary.md / summary.json, curves.png, pareto.png.
#pragma once

#include "m2as/trainers/evaluation/episode_seeds.h"

#include <cstdint>
#include <string>
#include <vector>

namespace m2as::trainers {

/// One setting of the grid: a config file and `--set` overrides on it.
struct ExperimentSetting {
  std::string name;
  std::string config;
  std::vector<std::string> sets;
  /// `state_icm_from: SETTING`: each run's state holds the ICM features of SETTING's run with the same M²VAE and seed
  /// (its checkpoint as env.state_icm; docs/design.md#icm-state). SETTING comes earlier in the file and trains an ICM
  /// on raw readings.
  std::string state_icm_from;
};

/// A block of episodes elsewhere: every trained team and the baselines evaluated again, without retraining, with
/// `--set` overrides (e.g. `world.objects.count=24`, `world.map=maps/office.yaml`): zero-shot transfer.
struct TransferBlock {
  std::string name;
  std::vector<std::string> sets;
};

/// A team's accuracy-path front (docs/design.md#fronts): settings that differ only in the travel cost λ_d, whose runs
/// with the same M²VAE and seed make one front, scored by front_area between `clairvoyant`'s and `tour`'s paths.
struct ExperimentFront {
  std::string name;
  std::vector<std::string> settings;
};

/// An experiment file (experiments/learnt_team.yaml): the M²VAEs, seeds, evaluation episodes,
/// the baselines evaluated once per setting and M²VAE, the reference setting of the paired
/// differences, and the settings in file order.
struct ExperimentSpec {
  std::string source;
  /// `vae: FILE` or `vaes: [FILE, ...]`: every setting trains on each of them with each seed.
  std::vector<std::string> vaes;
  std::vector<int64_t> seeds;
  int64_t episodes = 200;
  /// The block of episodes every run and the baselines are evaluated on (docs/design.md#episode-blocks): validation
  /// when the experiment chooses settings, test when it reports chosen ones.
  EvaluationSplit split = EvaluationSplit::kValidation;
  std::vector<std::string> baselines;
  /// `reference:` a setting's name or empty: every other setting's learnt team against it, paired
  /// by M²VAE and seed on the same episodes (docs/design.md#metrics).
  std::string reference;
  std::vector<ExperimentSetting> settings;
  /// `transfer: {NAME: [key=value, ...], ...}`: each run is also evaluated into its transfer-NAME/, the baselines into
  /// the baselines-NAME/ beside its seeds, on the same split; the report gives each block its own table and pairs.
  std::vector<TransferBlock> transfers;
  /// `fronts: {NAME: [setting, ...], ...}` (needs the baselines stop, clairvoyant and tour): the report's fronts,
  /// each run's area paired with the front that holds `reference`, and the baselines' fronts over the same settings.
  std::vector<ExperimentFront> fronts;
};

/// Reads and checks an experiment file (m2as::Error naming the file and the key; unknown keys,
/// duplicate or unsafe setting names, unknown baselines and missing config files are refused).
ExperimentSpec read_experiment(const std::string& path);

/// Trains and evaluates every setting × M²VAE × seed into out/<setting>/seed-<s> (with several
/// M²VAEs out/<setting>/vae-<j>/seed-<s>; evaluation in its eval/), the baselines on each
/// setting's and M²VAE's first run into the baselines/ beside the seeds, skipping what
/// has finished with the same configuration (and refusing a folder that holds another one), then each transfer
/// block's evaluations (also of runs finished before), then writes the report. Progress on stderr: runs done, the
/// current run, time left.
void run_experiment(const ExperimentSpec& spec, const std::string& out);

/// The report of finished runs alone (what run_experiment ends with): summary.json, summary.md
/// (mean ± sd over the runs; paired differences with bootstrap 95 % intervals of each setting's
/// team against its baselines and against the reference setting, runs resampled and then
/// episodes), curves.png (greedy evaluation during training, mean ± sd over runs) and pareto.png
/// (accuracy against path of every setting and baseline). Returns summary.md's text.
std::string write_experiment_report(const ExperimentSpec& spec, const std::string& out);

}  // namespace m2as::trainers
