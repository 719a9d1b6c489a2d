# m2as_world: the 2D world of docs/design.md#world (maps, objects, distance fields, sensors, rendering). Geometry in
# Eigen, images in OpenCV, map YAML with yaml-cpp. No LibTorch: its options structs use the TORCH_ARG macro of the
# standalone <torch/arg.h> (m2as_torch_arg: that header's folder only), and it is compiled without the precompiled
# torch/torch.h.
m2as_library(m2as_world envs/world NO_TORCH_PCH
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
  src/render.cpp
  src/tour.cpp)
target_link_libraries(m2as_world PUBLIC m2as_core m2as_torch_arg Eigen3::Eigen m2as_opencv PRIVATE yaml-cpp)
