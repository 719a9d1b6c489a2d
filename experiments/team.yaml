# Every object in view (docs/active_sensing.md#team-levers): the recommended team (configs/class_kl.yaml, I = 4)
# against I = N = 8 candidates, then the team's shared features added one at a time: the visit bits of every
# modality, the class belief's entropy, the legs between candidates read by the set layer, and deciding in turn
# (docs/design.md#policy-state, #set-layer, #in-turn). Validation block, the headline's two M²VAEs; the strongest
# baselines of each setting (at I = 8 the baselines see every object too), each setting paired with i4.
#   bash scripts/headline.sh   # once: the two M²VAEs (runs/headline/vae-{1,2})
#   m2as experiment --config experiments/team.yaml --out runs/team
# Paths are relative to the working directory (the repository's root).
vaes: [runs/headline/vae-1/checkpoint.pt, runs/headline/vae-2/checkpoint.pt]
seeds: [1, 2, 3, 4, 5]
episodes: 200
split: validation
baselines: [sweep, tour, greedy_stop, lookahead, clairvoyant]
reference: i4
settings:
  i4: {config: configs/class_kl.yaml}
  i8: {config: configs/class_kl.yaml, set: [env.candidates=8]}
  i8_visits: {config: configs/class_kl.yaml, set: [env.candidates=8, env.include_visits=true]}
  i8_entropy: {config: configs/class_kl.yaml, set: [env.candidates=8, env.include_entropy=true]}
  i8_set: {config: configs/class_kl.yaml, set: [env.candidates=8, env.include_entropy=true, env.include_legs=true]}
  i8_turn: {config: configs/class_kl.yaml, set: [env.candidates=8, env.include_entropy=true, env.decide_in_turn=true]}
  i4_turn: {config: configs/class_kl.yaml, set: [env.decide_in_turn=true]}
