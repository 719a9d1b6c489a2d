# envs/: two rooms, each a target, the build enforcing that the world does not need LibTorch.
# - world/ (m2as_world): the 2D world of docs/design.md#world: maps, objects, distance fields, sensors, rendering.
# - perceived/ (m2as_perceived_env): on top of the world and the M²VAE, the perceived environment of
#   docs/design.md#perceived-environment and the world's tri-modal data set.
add_subdirectory(world)
add_subdirectory(perceived)
