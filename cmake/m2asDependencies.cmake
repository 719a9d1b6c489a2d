# Finds m2as's dependencies (all Debian packages, see third_party_notes.md). Used by the build
# and by the installed m2asConfig.cmake, so consumers get the same imported targets.
find_package(Torch REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(fmt REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)  # SHA-256 of a run's inputs (trainers/run/provenance.h)

# Debian ships OpenCV's CMake package only with the meta package libopencv-dev; we install just
# the component packages we use, so find those components by hand.
if(NOT TARGET m2as_opencv)
  find_path(M2AS_OPENCV_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
  add_library(m2as_opencv INTERFACE IMPORTED)
  set_target_properties(m2as_opencv PROPERTIES INTERFACE_INCLUDE_DIRECTORIES ${M2AS_OPENCV_INCLUDE_DIR})
  foreach(component core imgproc imgcodecs videoio)
    find_library(M2AS_OPENCV_${component}_LIBRARY opencv_${component} REQUIRED)
    set_property(TARGET m2as_opencv APPEND PROPERTY INTERFACE_LINK_LIBRARIES ${M2AS_OPENCV_${component}_LIBRARY})
  endforeach()
endif()
find_package(ZLIB REQUIRED)

# <torch/arg.h> alone: the TORCH_ARG macro of the options structs, a standalone header. A library without LibTorch
# (m2as_world) links this for torch/arg.h's include folder, and neither the torch library nor its other headers.
if(NOT TARGET m2as_torch_arg)
  find_path(M2AS_TORCH_ARG_INCLUDE_DIR torch/arg.h HINTS ${TORCH_INCLUDE_DIRS} NO_DEFAULT_PATH REQUIRED)
  add_library(m2as_torch_arg INTERFACE IMPORTED)
  set_target_properties(m2as_torch_arg PROPERTIES INTERFACE_INCLUDE_DIRECTORIES ${M2AS_TORCH_ARG_INCLUDE_DIR})
endif()
