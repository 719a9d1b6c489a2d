#!/usr/bin/env bash
# The main job: installs what is missing, builds the `m2as` command and runs the default
# pipeline into runs/default: check the machine, generate the `mog` data, pretrain the M²VAE,
# evaluate it (summary.json, latent.png) and export it as TorchScript.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-runs/default}
bash scripts/setup.sh
bash scripts/build.sh m2as_cli
m2as=build/bin/m2as
$m2as doctor
$m2as generate-data --dataset mog --out "$out/data/mog" --seed 1
$m2as pretrain --config configs/mog.yaml --out "$out/vae-mog" --set data.dir="$out/data/mog"
$m2as export vae --checkpoint "$out/vae-mog/checkpoint.pt" --out "$out/vae-mog/m2vae.pt"
echo "main: done; results in $out (vae-mog/summary.json, latent.png, loss.png, m2vae.pt)"
