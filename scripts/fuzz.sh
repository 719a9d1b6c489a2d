#!/usr/bin/env bash
# Runs every libFuzzer harness of tests/fuzz for SECONDS each (default 60) under AddressSanitizer
# and UndefinedBehaviorSanitizer (docs/design.md#reliability). Needs clang and libclang-rt-14-dev
# (scripts/setup.sh installs them); builds build-sanitize/ first.
#   bash scripts/fuzz.sh [SECONDS] [HARNESS...]     e.g. bash scripts/fuzz.sh 600 dataset
#   bash scripts/fuzz.sh --ci [HARNESS...]          what .ci/run runs: a verdict of the commit alone
# Each harness starts from its seed corpus (tests/fuzz/corpus/NAME, real files) and the inputs of
# past findings (tests/fuzz/regressions/NAME); new inputs go to build-sanitize/fuzz/NAME/corpus,
# a crash to build-sanitize/fuzz/NAME/ (crash-*, leak-*, timeout-*). Exit status 1 on any finding.
# A timed run draws its seed at random (long runs find new inputs; docs/reliability.md records
# them). --ci replays every kept input once (the seed corpus and the regressions; no mutation), so
# the same commit always gets the same verdict: libFuzzer's mutations are not repeatable here even
# from a fixed seed (two 40 000-input runs of `dataset` from seed 24 and the same corpus ended at
# 950 and 924 covered edges), because the harnesses' coverage differs from run to run.
set -euo pipefail
cd "$(dirname "$0")/.."
ci=0
if [ "${1:-}" = "--ci" ]; then
  ci=1
  shift
  seconds=ci
else
  seconds=${1:-60}
  shift || true
fi
harnesses=("$@")
[ ${#harnesses[@]} -gt 0 ] || harnesses=(config ros_map dataset vae_checkpoint rl_checkpoint)
bash scripts/setup.sh
targets=()
for h in "${harnesses[@]}"; do targets+=("fuzz_$h"); done
bash scripts/build_sanitize.sh "${targets[@]}"
source scripts/sanitize_env.sh
failed=0
summary=""
for h in "${harnesses[@]}"; do
  work=build-sanitize/fuzz/$h
  [ $ci -eq 1 ] && rm -rf "$work/corpus"
  mkdir -p "$work/corpus"
  regressions=tests/fuzz/regressions/$h
  dirs=("$work/corpus" "tests/fuzz/corpus/$h")
  [ -d "$regressions" ] && dirs+=("$regressions")
  if [ $ci -eq 1 ]; then
    length=(-runs=0)  # the inputs of the folders once each, then stop
    echo "fuzz: $h, every kept input once"
  else
    length=(-max_total_time="$seconds")
    echo "fuzz: $h for ${seconds} s"
  fi
  set +e
  build-sanitize/bin/fuzz_$h "${length[@]}" -timeout=20 -rss_limit_mb=6144 -print_final_stats=1 \
    -artifact_prefix="$work/" "${dirs[@]}" > "$work/log" 2>&1
  rc=$?
  set -e
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$work/log" | grep -o '[0-9]*$' | tail -1)
  cov=$(grep -o 'cov: [0-9]*' "$work/log" | tail -1 | grep -o '[0-9]*')
  if [ $rc -ne 0 ]; then
    failed=1
    grep -E 'ERROR|SUMMARY|Test unit written|runtime error' "$work/log" | head -20
    summary+=$(printf '%-16s %10s executions  coverage %6s  FAILED (exit %d; see %s/log)' "$h" "${runs:-?}" "${cov:-?}" "$rc" "$work")$'\n'
  else
    summary+=$(printf '%-16s %10s executions  coverage %6s  no finding' "$h" "${runs:-?}" "${cov:-?}")$'\n'
  fi
done
if [ $ci -eq 1 ]; then
  printf '\nfuzz: every kept input once per harness\n%s' "$summary"
else
  printf '\nfuzz: %s s per harness\n%s' "$seconds" "$summary"
fi
exit $failed
