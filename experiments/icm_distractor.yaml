# Curiosity's noisy TV in sensing form (docs/design.md#distractor, docs/active_sensing.md#curiosity-distractor): the
# recommended team, the ICM on the policy state and the KL plus that ICM, trained and evaluated in the distractor world
# (configs/env_distractor.yaml: a fifth class, a blue cylinder whose material reading is drawn anew per reading, which
# only its colour identifies). A consistent class belief learns nothing more about it once the camera has seen it; a
# prediction-error reward keeps paying for its readings. The report's "Where the observations go" counts the
# observations per PoI of each class. η = 0.3 and everything else as in experiments/icm_vs_kl.yaml (chosen there on the
# validation block of the default world; nothing was tuned on these episodes).
#   m2as generate-data --config configs/env_distractor.yaml --out runs/distractor/data
#   m2as pretrain --config configs/env_distractor.yaml --set data.dir=runs/distractor/data --seed 1 --out runs/distractor/vae-1
#   m2as pretrain --config configs/env_distractor.yaml --set data.dir=runs/distractor/data --seed 2 --out runs/distractor/vae-2
#   m2as experiment --config experiments/icm_distractor.yaml --out runs/icm_distractor
# Paths are relative to the working directory (the repository's root).
vaes: [runs/distractor/vae-1/checkpoint.pt, runs/distractor/vae-2/checkpoint.pt]
seeds: [1, 2, 3, 4, 5]
episodes: 200
split: test
baselines: [nearest, stop, sweep, tour, greedy_stop, lookahead, clairvoyant]
reference: class_kl
settings:
  class_kl: {config: configs/team_distractor.yaml}
  icm_state: {config: configs/team_distractor.yaml, set: [curiosity.icm=true, curiosity.information=false]}
  kl_icm: {config: configs/team_distractor.yaml, set: [curiosity.icm=true]}
