#!/usr/bin/env bash
# The headline comparison (docs/active_sensing.md#headline): the recommended team (configs/class_kl.yaml) over
# 2 M²VAE seeds x 5 RL seeds against the strongest baselines on the test block, and the controls gamma = 0 (no
# planning in the DQN) and n = 1 (one-step returns) on the same runs' seeds; every comparison a paired difference
# with a two-stage bootstrap interval over runs and episodes (m2as compare). Into runs/headline (or $1); a stage whose
# output exists is skipped, so a killed run continues. About 40 min on two cores once the command is built.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-runs/headline}
bash scripts/setup.sh
bash scripts/build.sh m2as_cli
m2as=build/bin/m2as
start=$(date +%s)
stage() { echo "== headline: $* ($(( $(date +%s) - start )) s)"; }
policies=dqn,sweep,tour,greedy,greedy_stop,lookahead
[ -f "$out/data/env/train.pt" ] || $m2as generate-data --config configs/env.yaml --out "$out/data/env"
runs=() gamma0=() nstep1=()
for v in 1 2; do
  vae="$out/vae-$v"
  stage "M2VAE seed $v"
  [ -f "$vae/checkpoint.pt" ] || $m2as pretrain --config configs/env.yaml --set data.dir="$out/data/env" --seed "$v" \
    --out "$vae" --force
  for s in 1 2 3 4 5; do
    for setting in recommended gamma0 nstep1; do
      run="$vae/$setting-$s"
      case $setting in
        recommended) sets=() ;;
        gamma0) sets=(--set agent.gamma=0) ;;
        nstep1) sets=(--set replay.n_step=1) ;;
      esac
      stage "M2VAE $v, RL seed $s, $setting"
      [ -f "$run/checkpoint.pt" ] && [ -f "$run/summary.json" ] ||
        $m2as train --config configs/class_kl.yaml --vae "$vae/checkpoint.pt" "${sets[@]}" --seed "$s" --out "$run" --force
      pols=dqn
      [ "$setting" = recommended ] && pols=$policies
      [ -f "$run/test/evaluation.json" ] ||
        $m2as evaluate --checkpoint "$run/checkpoint.pt" --policies "$pols" --episodes 200 --split test --out "$run/test"
    done
    runs+=("$vae/recommended-$s/test") gamma0+=("$vae/gamma0-$s/test") nstep1+=("$vae/nstep1-$s/test")
  done
done
join() { local IFS=,; echo "$*"; }
stage "comparison"
$m2as compare --evaluations "$(join "${runs[@]}")" --add "gamma0=$(join "${gamma0[@]}")" \
  --add "nstep1=$(join "${nstep1[@]}")" --out "$out/comparison"
stage "done: $out/comparison/comparison.md"
