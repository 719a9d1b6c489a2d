# The learning levers around the recommended class-KL team (configs/class_kl.yaml: λ_d 0.7, 3-step
# returns) on the validation block (docs/active_sensing.md#experiments): n-step returns (1 and 5)
# and no planning in the DQN (γ = 0); each setting one change from the reference, 2 M²VAEs × 5
# training seeds (docs/active_sensing.md#experiments says which ran), every setting paired with
# the reference on the same episodes.
#   bash scripts/headline.sh   # once: the two M²VAEs (runs/headline/vae-{1,2})
#   m2as experiment --config experiments/dqn_levers.yaml --out runs/dqn_levers
# Paths are relative to the working directory (the repository's root).
vaes: [runs/headline/vae-1/checkpoint.pt, runs/headline/vae-2/checkpoint.pt]
seeds: [1, 2, 3, 4, 5]
episodes: 200
split: validation
baselines: [sweep, greedy_stop, lookahead]
reference: recommended
settings:
  recommended: {config: configs/class_kl.yaml}
  nstep1: {config: configs/class_kl.yaml, set: [replay.n_step=1]}
  nstep5: {config: configs/class_kl.yaml, set: [replay.n_step=5]}
  gamma0: {config: configs/class_kl.yaml, set: [agent.gamma=0.0]}
