#!/usr/bin/env bash
# Installs what is missing, builds everything and runs all tests (GoogleTest through CTest).
#   bash scripts/test.sh               the Release build in build/, every test
#   bash scripts/test.sh --sanitize    the AddressSanitizer + UndefinedBehaviorSanitizer build in
#                                      build-sanitize/ (scripts/build_sanitize.sh), the fast tests
#                                      (all but the `slow` label) under it
# Further args go to ctest (e.g. -R Dataset).
set -euo pipefail
cd "$(dirname "$0")/.."
if [ "${1:-}" = "--sanitize" ]; then
  shift
  bash scripts/setup.sh
  bash scripts/build_sanitize.sh m2as_tests m2as_cli
  source scripts/sanitize_env.sh
  ctest --test-dir build-sanitize --output-on-failure -j2 -LE slow -E '^Format$' "$@"
  exit 0
fi
bash scripts/setup.sh
bash scripts/build.sh
ctest --test-dir build --output-on-failure -j2 "$@"
