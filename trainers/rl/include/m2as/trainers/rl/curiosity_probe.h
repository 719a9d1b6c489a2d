// Boredom, measured (docs/design.md#curiosity): a fixed probe of first observations, the ones the `nearest` baseline
// makes on the training evaluation's episodes, on which every evaluation reads the ICM's raw curiosity reward. The
// KL's reward of the same observations is their class information, which the frozen M²VAE and class belief keep
// the same for the whole run; the ICM's falls as its forward model learns what they show.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <vector>

#include "m2as/agents/curiosity.h"
#include "m2as/data/dataset.h"
#include "m2as/envs/perceived/perceived_env.h"
#include "m2as/torch_modules/m2vae.h"
#include "m2as/trainers/evaluation/rollout.h"
#include "m2as/trainers/rl/rl_config.h"

namespace m2as::trainers {

/// curiosity.icm, at every evaluation: the raw curiosity reward r_i = η · ½‖φ̂ − φ‖² of the run's fixed probe of first
/// observations, the reward the DQN then gains for them (r_i · Curiosity::reward_scale(), the normalised r̃_i), and
/// their class information, the KL's reward of the same observations.
struct CuriosityProbe {
  double icm_reward = 0, icm_reward_used = 0, class_information = 0;
};

/// What curiosity.input gives the ICM as a robot's observation of one step: (o_t, o_{t+1}) for the deciding rows,
/// with the readings the robots took last kept per batch row (zeros at an episode's start; a NOP sees nothing new).
class CuriosityObservations {
 public:
  explicit CuriosityObservations(CuriosityInput input) : input_(input) {}
  /// Observations before and after of the step's rows, float [R, 2, X]: the decision states and `next_state`
  /// (kState), or the last and the new readings (kReadings, which then remembers the new ones).
  torch::Tensor window(const envs::PerceivedEnv& env, const RolloutStep& step, const torch::Tensor& next_state);

 private:
  CuriosityInput input_;
  torch::Tensor last_reading_;  // [E·K, X]
};

class CuriosityProbeSet {
 public:
  /// Plays `nearest` on `episodes` episodes from `first_seed` (the training evaluation's) in `env` and keeps every
  /// first observation of a PoI (by any robot), as 1-step windows of what `config` lets the ICM observe.
  static CuriosityProbeSet collect(envs::PerceivedEnv& env, const RLConfig& config, uint64_t first_seed,
                                   int64_t episodes);

  /// The mean raw ICM reward of the probe and its mean class information.
  CuriosityProbe measure(agents::Curiosity& curiosity) const;
  int64_t size() const { return windows_.size(); }
  const agents::Transitions& windows() const { return windows_; }

 private:
  agents::Transitions windows_;
  double class_information_ = 0;
};

/// What the embeddings hold (docs/design.md#curiosity): the accuracy on the M²VAE's test split of one Gaussian naive
/// Bayes probe of an object's class, fitted on its train split, from the ICM's features φ of raw readings and from the
/// M²VAE's means μ. Per modality (one reading; a single modality identifies at most half the classes) and of all
/// three: the ICM's φ of each modality side by side, μ of each side by side, and the fused μ of the joint encoder.
struct EmbeddingProbe {
  std::vector<std::string> modalities;
  std::vector<double> icm, vae;  ///< per modality
  double icm_all = 0, vae_all = 0, vae_fused = 0;
};

/// The probe of a run's ICM on readings (curiosity.input readings: its observations are readings padded with zeros to
/// its input size, its heads the M²VAE's modalities). m2as::Error when the ICM does not take those readings.
EmbeddingProbe probe_embeddings(torch_modules::M2VAE& vae, torch_modules::ICM& icm, const data::Dataset& train,
                                const data::Dataset& test);

}  // namespace m2as::trainers
