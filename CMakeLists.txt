cmake_minimum_required(VERSION 3.18)
project(m2as VERSION 0.1.0 LANGUAGES CXX)

# Release by default: LibTorch code is 10-50x slower in Debug.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(M2AS_BUILD_TESTS "Build the GoogleTest suite" ON)
option(M2AS_BUILD_BENCH "Build the Google Benchmark suite" ON)
# The Python module (python/, docs/python.md): needs pybind11-dev and python3-torch; scripts/build.sh turns it on.
option(M2AS_BUILD_PYTHON "Build the Python module m2as" OFF)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(GNUInstallDirs)
include(m2asDependencies)   # Torch, Eigen, OpenCV components, fmt, yaml-cpp, CLI11
include(m2asSanitize)      # M2AS_SANITIZE, M2AS_FUZZ

# One precompiled torch/torch.h for all libraries (compiled -fPIC) and one for all executables
# (-fPIE): a precompiled header is only reused by targets compiled with the same flags.
add_library(m2as_pch OBJECT cmake/pch.cpp)
target_link_libraries(m2as_pch PUBLIC torch)
target_precompile_headers(m2as_pch PUBLIC <torch/torch.h>)
add_executable(m2as_pch_exe cmake/pch_main.cpp)
target_link_libraries(m2as_pch_exe PRIVATE torch)
target_precompile_headers(m2as_pch_exe PRIVATE <torch/torch.h>)

# m2as_library(name folder [NO_TORCH_PCH] sources...): a library whose headers are folder/include. NO_TORCH_PCH: without
# the precompiled torch/torch.h, for a library without LibTorch (m2as_world), whose sources must then not see it.
function(m2as_library name folder)
  cmake_parse_arguments(PARSE_ARGV 2 arg "NO_TORCH_PCH" "" "")
  add_library(${name} ${arg_UNPARSED_ARGUMENTS})
  target_include_directories(${name} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/${folder}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_compile_features(${name} PUBLIC cxx_std_17)  # exported: consumers need C++17 too
  if(NOT arg_NO_TORCH_PCH)
    target_precompile_headers(${name} REUSE_FROM m2as_pch)
  endif()
  target_compile_options(${name} PRIVATE -Wall -Wextra)
endfunction()

add_subdirectory(core)
add_subdirectory(data)
add_subdirectory(torch_modules)
add_subdirectory(envs)
add_subdirectory(agents)
add_subdirectory(trainers)

# m2as::m2as: everything a LibTorch user links.
add_library(m2as INTERFACE)
target_link_libraries(m2as INTERFACE m2as_core m2as_data m2as_torch_modules m2as_world m2as_perceived_env m2as_agents m2as_trainers)
add_library(m2as::m2as ALIAS m2as)

if(M2AS_BUILD_PYTHON)
  add_subdirectory(python)
endif()
if(M2AS_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(M2AS_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
if(M2AS_BUILD_BENCH)
  add_subdirectory(bench)
endif()

# ---- install rules and the exported CMake package ----
set(M2AS_TRAINER_ROOMS run plot evaluation world vae rl experiment cli)
set(M2AS_TRAINER_TARGETS m2as_trainers)
foreach(room ${M2AS_TRAINER_ROOMS})
  list(APPEND M2AS_TRAINER_TARGETS m2as_trainers_${room})
endforeach()
install(TARGETS m2as m2as_core m2as_data m2as_torch_modules m2as_world m2as_perceived_env m2as_agents ${M2AS_TRAINER_TARGETS}
  EXPORT m2asTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS m2as_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
set(M2AS_INCLUDE_FOLDERS core data torch_modules envs/world envs/perceived agents)
foreach(room ${M2AS_TRAINER_ROOMS})
  list(APPEND M2AS_INCLUDE_FOLDERS trainers/${room})
endforeach()
foreach(folder ${M2AS_INCLUDE_FOLDERS})
  install(DIRECTORY ${folder}/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endforeach()
install(EXPORT m2asTargets NAMESPACE m2as:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/m2as)
include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/m2asConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/m2asConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/m2as)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/m2asConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES
  ${CMAKE_CURRENT_BINARY_DIR}/m2asConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/m2asConfigVersion.cmake
  cmake/m2asDependencies.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/m2as)
