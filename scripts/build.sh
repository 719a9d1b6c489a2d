#!/usr/bin/env bash
# Configures (Release, with the Python module) and builds m2as into build/ with two jobs. Extra args: build targets.
set -euo pipefail
cd "$(dirname "$0")/.."
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DM2AS_BUILD_PYTHON=ON > build.configure.log 2>&1 || { cat build.configure.log; exit 1; }
if [ $# -gt 0 ]; then
  for t in "$@"; do cmake --build build -j2 --target "$t"; done
else
  cmake --build build -j2
fi
