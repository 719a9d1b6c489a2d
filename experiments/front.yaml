# The accuracy-travel front of the coordinating team (docs/active_sensing.md#front): every object in view, the class
# belief's entropy and deciding in turn, over the travel cost λ_d, on the test block, against stop-aware greedy and
# lookahead at the same λ_d (both act on it), tour and clairvoyant; 2 M²VAEs × 5 training seeds.
#   bash scripts/headline.sh   # once: the two M²VAEs (runs/headline/vae-{1,2})
#   m2as experiment --config experiments/front.yaml --out runs/front
# Paths are relative to the working directory (the repository's root).
vaes: [runs/headline/vae-1/checkpoint.pt, runs/headline/vae-2/checkpoint.pt]
seeds: [1, 2, 3, 4, 5]
episodes: 200
split: test
baselines: [tour, greedy_stop, lookahead, clairvoyant]
reference: t0_7
settings:
  t0_3: {config: configs/class_kl.yaml, set: [env.candidates=8, env.include_entropy=true, env.decide_in_turn=true, env.travel_cost=0.3]}
  t0_5: {config: configs/class_kl.yaml, set: [env.candidates=8, env.include_entropy=true, env.decide_in_turn=true, env.travel_cost=0.5]}
  t0_7: {config: configs/class_kl.yaml, set: [env.candidates=8, env.include_entropy=true, env.decide_in_turn=true]}
  t1_0: {config: configs/class_kl.yaml, set: [env.candidates=8, env.include_entropy=true, env.decide_in_turn=true, env.travel_cost=1.0]}
