# The recommended class-KL team (configs/class_kl.yaml, 3-step returns) over the travel cost λ_d,
# the accuracy-travel trade-off, on the validation block (docs/active_sensing.md#experiments),
# against the strongest baselines at each λ_d (stop-aware greedy and the lookahead planner act on
# it) and paired with the shipped λ_d 0.7; 2 M²VAEs × 5 training seeds.
#   bash scripts/headline.sh   # once: the two M²VAEs (runs/headline/vae-{1,2})
#   m2as experiment --config experiments/learnt_team.yaml --out runs/learnt_team
# Paths are relative to the working directory (the repository's root).
vaes: [runs/headline/vae-1/checkpoint.pt, runs/headline/vae-2/checkpoint.pt]
seeds: [1, 2, 3, 4, 5]
episodes: 200
split: validation
baselines: [sweep, greedy_stop, lookahead, clairvoyant]
reference: l0_7
settings:
  l0_4: {config: configs/class_kl.yaml, set: [env.travel_cost=0.4]}
  l0_7: {config: configs/class_kl.yaml}
  l1_0: {config: configs/class_kl.yaml, set: [env.travel_cost=1.0]}
  l1_5: {config: configs/class_kl.yaml, set: [env.travel_cost=1.5]}
