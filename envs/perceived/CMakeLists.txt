# m2as_perceived_env: on top of the world (m2as_world) and the M²VAE, the perceived environment of
# docs/design.md#perceived-environment (its state layout, class belief, world cache, lattice rule, steps and expected
# gains) and the `env` data set of docs/design.md#data-sets (tensors: a data::Dataset). LibTorch.
m2as_library(m2as_perceived_env envs/perceived
  src/env_data.cpp
  src/state_layout.cpp
  src/class_belief.cpp
  src/world_cache.cpp
  src/lattice.cpp
  src/perceived_env.cpp
  src/expected_gains.cpp
  src/tour_lengths.cpp)
target_link_libraries(m2as_perceived_env PUBLIC m2as_world m2as_torch_modules m2as_data)
