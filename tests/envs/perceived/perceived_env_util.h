// Helpers of the tests that play the perceived environment: a small untrained M²VAE with the
// world's modalities, small environment options (a 5 m × 5 m procedural map) and a candidate's slot.
#pragma once

#include <torch/torch.h>

#include "m2as/envs/perceived/perceived_env.h"
#include "m2as/torch_modules/m2vae.h"

namespace m2as::testing {

/// An untrained M²VAE with the world's modalities (camera 96, lidar 64, proximity 64): enough for
/// structural tests. Seeded, so every call gives the same weights.
inline torch_modules::M2VAE env_vae() {
  torch::manual_seed(0);
  return torch_modules::M2VAE(torch_modules::M2VAEOptions({{"camera", 96}, {"lidar", 64}, {"proximity", 64}})
                                  .trunk_hidden({16})
                                  .fusion_hidden({8})
                                  .decoder_hidden({16}));
}

/// `objects` objects on a 5 m × 5 m procedural map, I = 4 candidates, the default sensors.
inline envs::PerceivedEnvOptions small_env_options(int objects = 5) {
  return envs::PerceivedEnvOptions()
      .world(envs::WorldOptions()
                 .objects(envs::ObjectOptions().count(objects))
                 .generator(envs::MapGeneratorOptions().width(5).height(5)))
      .candidates(4);
}

/// Action index of `object` among robot row r's candidates (−1 if absent).
inline int slot_of(const envs::RobotBatch& b, int r, int object) {
  for (int i = 0; i < b.candidate_object.size(1); ++i)
    if (b.candidate_object[r][i].item<int64_t>() == object) return i;
  return -1;
}

}  // namespace m2as::testing
