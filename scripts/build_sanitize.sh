#!/usr/bin/env bash
# Builds m2as with AddressSanitizer + UndefinedBehaviorSanitizer into build-sanitize/ (two jobs):
# with clang (and libclang-rt-14-dev) also the libFuzzer harnesses of tests/fuzz; with only gcc the
# sanitizers alone. Extra args: build targets (default: the tests, the command and the harnesses).
set -euo pipefail
cd "$(dirname "$0")/.."
if command -v clang++ > /dev/null && [ -e "$(clang++ -print-runtime-dir)/libclang_rt.fuzzer-$(uname -m).a" ]; then
  flags=(-DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ -DM2AS_FUZZ=ON)
else
  echo "build_sanitize: no clang with libFuzzer; gcc with the sanitizers only (no fuzz harnesses)"
  flags=(-DM2AS_SANITIZE=ON)
fi
cmake -S . -B build-sanitize -DCMAKE_BUILD_TYPE=Release -DM2AS_BUILD_BENCH=OFF "${flags[@]}" \
  > build-sanitize.configure.log 2>&1 || { cat build-sanitize.configure.log; exit 1; }
if [ $# -gt 0 ]; then
  for t in "$@"; do cmake --build build-sanitize -j2 --target "$t"; done
else
  cmake --build build-sanitize -j2
fi
