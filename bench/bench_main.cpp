// The benchmarks' main: Google Benchmark's, after the allocator setting the `m2as` command uses
// (core/memory.h), so that the figures are those of a training run.
#include <benchmark/benchmark.h>

#include "m2as/core/memory.h"

int main(int argc, char** argv) {
  m2as::keep_freed_memory();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
