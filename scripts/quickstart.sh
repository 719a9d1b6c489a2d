#!/usr/bin/env bash
# The quick start (README, "Quick start"): a small tri-modal data set of the 2D world, a short M²VAE pretraining,
# a few rounds of the multi-headed DQN and one evaluation beside three baselines, into
# runs/quickstart (or $1). About a minute on two cores once the command is built; every stage
# starts over (--force), so it can be run again.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-runs/quickstart}
bash scripts/setup.sh
bash scripts/build.sh m2as_cli
m2as=build/bin/m2as
start=$(date +%s)
$m2as generate-data --config configs/env.yaml --samples 8000 --out "$out/data"
$m2as pretrain --config configs/env.yaml --set data.dir="$out/data" --set train.epochs=15 --out "$out/vae" --force
$m2as train --config configs/active_sensing.yaml --vae "$out/vae/checkpoint.pt" --set train.rounds=10 \
  --set train.eval_every=5 --out "$out/rl" --force
$m2as evaluate --checkpoint "$out/rl/checkpoint.pt" --policies dqn,random,nearest,sweep --episodes 40 \
  --out "$out/eval"
echo "quickstart: done in $(( $(date +%s) - start )) s; the run folders are in $out (docs/run_folders.md)"
