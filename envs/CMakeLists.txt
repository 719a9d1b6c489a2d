# m2as_envs: the 2D world of docs/design.md#world (maps, objects, distance fields, sensors, rendering) and,
# on top of it and the M²VAE, the perceived environment of docs/design.md#perceived-environment. Geometry in Eigen, images
# in OpenCV, map YAML with yaml-cpp; LibTorch only where embeddings are (perceived_env).
m2as_library(m2as_envs envs
  src/geometry.cpp
  src/grid_map.cpp
  src/ros_map.cpp
  src/map_generator.cpp
  src/object_classes.cpp
  src/objects.cpp
  src/nav_grid.cpp
  src/distance_field.cpp
  src/placement.cpp
  src/ray_cast.cpp
  src/sensors.cpp
  src/world.cpp
  src/env_data.cpp
  src/render.cpp
  src/state_layout.cpp
  src/class_belief.cpp
  src/world_cache.cpp
  src/lattice.cpp
  src/perceived_env.cpp
  src/expected_gains.cpp)
target_link_libraries(m2as_envs PUBLIC m2as_torch_modules m2as_data Eigen3::Eigen m2as_opencv PRIVATE yaml-cpp)
