# m2as_core: what every folder shares, below all others: the error type, atomic file writes,
# seeded random streams, enum <-> name tables, image files, the allocator setting and the zip
# container check of LibTorch files, the build's version and commit. No LibTorch.
set(M2AS_VERSION_CPP ${CMAKE_CURRENT_BINARY_DIR}/generated/version.cpp)
# Written once now (so that the source exists when the build is generated) and again at every build.
execute_process(COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DVERSION=${PROJECT_VERSION}
                -DOUT=${M2AS_VERSION_CPP} -P ${PROJECT_SOURCE_DIR}/cmake/m2asVersion.cmake)
add_custom_target(m2as_version_stamp
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DVERSION=${PROJECT_VERSION}
          -DOUT=${M2AS_VERSION_CPP} -P ${PROJECT_SOURCE_DIR}/cmake/m2asVersion.cmake
  BYPRODUCTS ${M2AS_VERSION_CPP}
  COMMENT "m2as version and git commit"
  VERBATIM)
add_library(m2as_core src/atomic_file.cpp src/image.cpp src/interrupt.cpp src/memory.cpp src/zip_archive.cpp
  ${M2AS_VERSION_CPP})
add_dependencies(m2as_core m2as_version_stamp)
target_include_directories(m2as_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(m2as_core PUBLIC cxx_std_17)
target_compile_options(m2as_core PRIVATE -Wall -Wextra)
target_link_libraries(m2as_core PUBLIC fmt::fmt PRIVATE m2as_opencv ZLIB::ZLIB)
