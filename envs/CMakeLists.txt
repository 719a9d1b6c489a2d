# m2as_envs: the 2D world of SPEC §4 (maps, objects, distance fields, sensors). No LibTorch:
# geometry in Eigen, images in OpenCV, map YAML with yaml-cpp; only the header-only error type
# of data/ is used (include directory, no link to m2as_data).
add_library(m2as_envs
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
  src/world.cpp)
target_include_directories(m2as_envs PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/../data/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(m2as_envs PUBLIC Eigen3::Eigen m2as_opencv PRIVATE yaml-cpp)
target_compile_options(m2as_envs PRIVATE -Wall -Wextra)
