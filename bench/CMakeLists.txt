# m2as_bench: Google Benchmark at the sizes of docs/design.md#benchmarks.
find_package(benchmark REQUIRED)
file(GLOB M2AS_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
add_executable(m2as_bench ${M2AS_BENCH_SOURCES})
target_link_libraries(m2as_bench PRIVATE m2as benchmark::benchmark)  # bench_main.cpp is the main
target_precompile_headers(m2as_bench REUSE_FROM m2as_pch_exe)
