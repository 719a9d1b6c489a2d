# libFuzzer harnesses, one per loader of user-supplied bytes (docs/design.md#reliability).
# scripts/fuzz.sh runs each on its seed corpus in corpus/<name>/ and its regressions/<name>/.
file(GLOB M2AS_FUZZ_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
foreach(source ${M2AS_FUZZ_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE m2as m2as_opencv ZLIB::ZLIB)
  # Compiled with the project's -fsanitize=fuzzer-no-link (same flags as the shared precompiled
  # header); linking with -fsanitize=fuzzer adds libFuzzer's main.
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/tests)
  target_precompile_headers(${name} REUSE_FROM m2as_pch_exe)
endforeach()
