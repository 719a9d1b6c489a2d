#!/usr/bin/env bash
# The main job: installs what is missing, builds the `m2as` command and runs the default
# pipeline into runs/default (docs/design.md end to end, default configs): 9 min 14 s on this
# two-core machine once the packages are installed and the command is built (measured at commit
# 2c74039; docs/active_sensing.md#default-pipeline, the tables also in the README's "Results"):
#   doctor -> mog: generate, pretrain, export (the FUSION paper's check) ->
#   env: generate the tri-modal data of the 2D world, pretrain the M²VAE on it, export it ->
#   train the multi-headed DQN on the perceived environment twice, the paper's latent_kl team and
#   the recommended team (configs/team.yaml: class_kl with every object in view and deciding in turn)
#   -> export the policies -> render one episode each -> evaluate each team against the baselines on
#   200 unseen episodes.
# It ends with the two evaluation tables (runs/default/evaluation{,-team}/evaluation.md).
# Every stage starts over (--force): a second run replaces the first one's results.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-runs/default}
bash scripts/setup.sh
bash scripts/build.sh m2as_cli
m2as=build/bin/m2as
start=$(date +%s)
stage() { echo; echo "== main: $* ($(( $(date +%s) - start )) s)"; }

stage "machine"
$m2as doctor

stage "mog: the FUSION paper's data set"
$m2as generate-data --dataset mog --out "$out/data/mog" --seed 1
$m2as pretrain --config configs/mog.yaml --out "$out/vae-mog" --set data.dir="$out/data/mog" --force
$m2as export vae --checkpoint "$out/vae-mog/checkpoint.pt" --out "$out/vae-mog/m2vae.pt"

stage "env: the 2D world's tri-modal data and its M2VAE"
$m2as render-world --config configs/env.yaml --seed 7 --out "$out/world.png"
$m2as generate-data --config configs/env.yaml --out "$out/data/env"
$m2as pretrain --config configs/env.yaml --set data.dir="$out/data/env" --out "$out/vae-env" --force
$m2as export vae --checkpoint "$out/vae-env/checkpoint.pt" --out "$out/vae-env/m2vae.pt"

stage "active sensing: the paper's team (latent_kl) on the perceived environment"
$m2as train --config configs/active_sensing.yaml --vae "$out/vae-env/checkpoint.pt" --out "$out/rl" --force
$m2as export policy --checkpoint "$out/rl/checkpoint.pt" --out "$out/rl/policy.pt"
$m2as render-episode --checkpoint "$out/rl/checkpoint.pt" --seed 1000000000 --out "$out/episode"

stage "active sensing: the recommended team (class_kl, every object in view, deciding in turn)"
$m2as train --config configs/team.yaml --vae "$out/vae-env/checkpoint.pt" --out "$out/rl-team" --force
$m2as export policy --checkpoint "$out/rl-team/checkpoint.pt" --out "$out/rl-team/policy.pt"
$m2as render-episode --checkpoint "$out/rl-team/checkpoint.pt" --seed 1000000000 --out "$out/episode-team"

# Each team beside the baselines, on the same 200 episodes; team returns and most-informative
# actions are in each run's own reward measure.
stage "evaluation of the paper's team on 200 episodes never used in training"
$m2as evaluate --checkpoint "$out/rl/checkpoint.pt" --policies dqn,random,nearest,sweep,tour,oracle,greedy,greedy_stop,lookahead,clairvoyant \
  --episodes 200 --out "$out/evaluation"
stage "evaluation of the recommended team on the same episodes"
$m2as evaluate --checkpoint "$out/rl-team/checkpoint.pt" \
  --policies dqn,random,nearest,sweep,tour,oracle,greedy,greedy_stop,lookahead,clairvoyant --episodes 200 --out "$out/evaluation-team"
echo
echo "latent_kl (the paper's reward):"
cat "$out/evaluation/evaluation.md"
echo
echo "the recommended team (configs/team.yaml):"
cat "$out/evaluation-team/evaluation.md"
stage "done: results in $out"
