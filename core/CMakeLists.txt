# m2as_core: what every folder shares, below all others: the error type, atomic file writes,
# seeded random streams, enum <-> name tables, image files, the allocator setting and the zip
# container check of LibTorch files. No LibTorch.
add_library(m2as_core src/atomic_file.cpp src/image.cpp src/interrupt.cpp src/memory.cpp src/zip_archive.cpp)
target_include_directories(m2as_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(m2as_core PUBLIC cxx_std_17)
target_compile_options(m2as_core PRIVATE -Wall -Wextra)
target_link_libraries(m2as_core PUBLIC fmt::fmt PRIVATE m2as_opencv ZLIB::ZLIB)
