// The `env` data set of docs/design.md#data-sets: tri-modal readings (camera, lidar, proximity) of objects of the
// world of docs/design.md#world from random viewpoints, with class labels: what the perceived environment's
// M²VAE is pretrained on.
//
// How it is drawn (all from EnvDataOptions::seed, so the same options give the same tensors):
// - `worlds` random worlds, world w from make_world(options, derive_seed(derive_seed(seed, w), a))
//   with attempt a = 0 (on one loaded map when options.map_yaml is set; only objects and robots
//   then differ). When a world's objects or robots do not fit, attempt a + 1 is built instead
//   (at most `max_world_failures` attempts, then the last error is thrown).
// - The first round(worlds · test_fraction) worlds (at least 1) give the test split, the others
//   the train split, so test readings come from worlds the model has not seen; each split's
//   samples are spread evenly over its worlds.
// - Per sample: an object of the world, then one reading per modality, each from its own
//   random viewpoint of that object (envs::observe: a uniform viewpoint on the standoff ring,
//   pose noise, sensor noise). So the three readings of a sample share the object, not the pose.
// - Balanced classes (`balanced`, the default): each world's objects get class ids round-robin
//   (object n of world w has class (n + w) mod C) and samples cycle through the objects from a
//   random start, so every class gets the same share up to one sample per world (exactly equal
//   when objects.count is a multiple of C). Otherwise classes are drawn as make_world draws
//   them (uniform) and objects uniformly.
// - Each split is shuffled (torch::randperm from a generator seeded from `seed`).
#pragma once

#include <cstdint>
#include <functional>
#include <utility>

#include <torch/arg.h>
#include "m2as/data/dataset.h"
#include "m2as/envs/world/world.h"

namespace m2as::envs {

/// Example: `EnvDataOptions().samples(4000).worlds(40).seed(3)`.
struct EnvDataOptions {
  /// Samples in both splits together (>= 2 when test_fraction > 0).
  TORCH_ARG(int64_t, samples) = 30000;
  /// Share of the samples (and of the worlds) in the test split, in (0, 0.5].
  TORCH_ARG(double, test_fraction) = 0.1;
  TORCH_ARG(uint64_t, seed) = 1;
  /// Number of random worlds the samples are drawn from (>= 2: train and test worlds differ).
  /// More worlds give more varied objects and backgrounds; building a default world (18 ms)
  /// costs about as much as 500 samples (three readings each), so with the default 600 samples
  /// per world building worlds does not dominate.
  TORCH_ARG(int64_t, worlds) = 50;
  /// Equal class shares (see the file comment).
  TORCH_ARG(bool, balanced) = true;
  /// Attempts per world (a world that fails to build, e.g. no room for the objects, is redrawn).
  TORCH_ARG(int, max_world_failures) = 20;

 public:
  /// Throws m2as::Error naming `where` and the key for out-of-range values.
  void validate(const std::string& where = "env data options") const;
};

/// Called after each world with (samples done, samples in total).
using EnvDataProgress = std::function<void(int64_t done, int64_t total)>;

/// (train, test): modalities "camera", "lidar", "proximity" in that order, each float32 [N, D_m]
/// with values in [0, 1], and int64 labels (class ids of options.classes()). Throws m2as::Error
/// for bad options (world's or data's) or when worlds cannot be built.
std::pair<data::Dataset, data::Dataset> make_env_dataset(const WorldOptions& world, const EnvDataOptions& options,
                                                         const EnvDataProgress& progress = {});

}  // namespace m2as::envs
