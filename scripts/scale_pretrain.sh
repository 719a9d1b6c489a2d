#!/bin/bash
# Data-parallel pretraining's speed-up on this machine (docs/distributed.md#figures): the env
# M²VAE of configs/env.yaml for 3 epochs as 1 process x 1 thread and as 2 processes x 1 thread
# (RANK / WORLD_SIZE set by hand), for each global batch size given (default: 128 512 2048).
# Prints the training samples per second of epochs 2-3 and their ratio. Needs the env data set of
# the default pipeline (bash scripts/main.sh) or DATA=folder.
set -euo pipefail
cd "$(dirname "$0")/.."
m2as=${M2AS:-build/bin/m2as}
data=${DATA:-runs/default/data/env}
out=${OUT:-runs/scale}
port=${MASTER_PORT:-29800}
common=(--config configs/env.yaml --set "data.dir=$data" --set train.epochs=3 --set threads=1)
rate() { tail -n 2 "$1/metrics.csv" | cut -d, -f3 | awk '{s += $1} END {printf "%.0f", s / NR}'; }
for b in ${@:-128 512 2048}; do
  rm -rf "$out/one-$b" "$out/two-$b" && mkdir -p "$out"
  "$m2as" pretrain "${common[@]}" --set train.batch_size="$b" --out "$out/one-$b" > "$out/one-$b.log" 2>&1
  port=$((port + 1))
  pids=()
  for r in 0 1; do
    RANK=$r WORLD_SIZE=2 MASTER_ADDR=127.0.0.1 MASTER_PORT=$port \
      "$m2as" pretrain "${common[@]}" --set train.batch_size="$b" --out "$out/two-$b" > "$out/two-$b-rank$r.log" 2>&1 &
    pids+=($!)
  done
  wait "${pids[@]}"
  one=$(rate "$out/one-$b") two=$(rate "$out/two-$b")
  echo "batch $b: 1 process $one samples/s, 2 processes $two samples/s, ratio $(awk "BEGIN {printf \"%.2f\", $two / $one}")"
done
