#!/usr/bin/env bash
# The mnist-fashion figures of docs/m2vae.md#mnist-fashion: test ELBO and coherence per subset for
# the M²VAE with derived and uniform weighting, PoE and MoPoE, all with the same seed and epochs.
# Usage: scripts/compare_mnist_fashion.sh [OUT_DIR=runs/mnist-fashion] [extra m2as --set args...]
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-runs/mnist-fashion}
shift || true
bash scripts/get_mnist_fashion.sh .cache/mnist-fashion
[ -x build/bin/m2as ] || { cmake -S . -B build -DCMAKE_BUILD_TYPE=Release && cmake --build build -j2 --target m2as_cli; }
for variant in "m2vae derived" "m2vae uniform" "poe derived" "mopoe derived"; do
  set -- $variant
  name="$1-$2"
  build/bin/m2as pretrain --config configs/mnist_fashion.yaml --out "$out/$name" --force \
    --set model.fusion="$1" --set model.weighting="$2" "${@:3}"
done
python3 - "$out" <<'PY'
import json, sys, os
out = sys.argv[1]
rows = []
for name in ["m2vae-derived", "m2vae-uniform", "poe-derived", "mopoe-derived"]:
    s = json.load(open(os.path.join(out, name, "summary.json")))
    rows.append((name, s))
subsets = list(rows[0][1]["test_elbo"].keys())
subsets.sort(key=lambda n: (n.count("_"), n))
print("| model | " + " | ".join(f"ELBO {s}" for s in subsets) + " | " + " | ".join(f"coherence {s}" for s in subsets) + " |")
print("|---" * (1 + 2 * len(subsets)) + "|")
for name, s in rows:
    print(f"| {name} | " + " | ".join(f"{s['test_elbo'][k]:.1f}" for k in subsets) + " | "
          + " | ".join(f"{s['coherence_accuracy'][k]:.3f}" for k in subsets) + " |")
PY
