# Sourced by scripts/test.sh --sanitize and scripts/fuzz.sh: how the AddressSanitizer /
# UndefinedBehaviorSanitizer build runs (docs/design.md#reliability). Distinct exit codes, so
# that a sanitizer report in a command that a test expects to fail with 1 still fails the test.
M2AS_SAN_DIR="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)/tests/sanitizers"
export ASAN_OPTIONS="exitcode=86:detect_leaks=1:abort_on_error=0:strict_string_checks=1:detect_stack_use_after_return=0:check_initialization_order=1:suppressions=$M2AS_SAN_DIR/asan.supp"
export UBSAN_OPTIONS="exitcode=87:halt_on_error=1:print_stacktrace=1:suppressions=$M2AS_SAN_DIR/ubsan.supp"
export LSAN_OPTIONS="exitcode=88:suppressions=$M2AS_SAN_DIR/lsan.supp:print_suppressions=0"
