# Zero-shot transfer (docs/active_sensing.md#transfer): the class-KL team (configs/class_kl.yaml, I = 4), the
# same team with every object in view (I = 8) and the recommended team (configs/team.yaml: I = 8, the class belief's entropy, deciding in
# turn), trained on 8 objects and 3 robots on generated 8 m maps, evaluated
# without retraining on 16 and 24 objects and on the office map of maps/, on the test block, against the strongest
# baselines of each block; 2 M²VAEs × 5 training seeds (run: 2 × 3, the coordinating team 2 × 5), 100 episodes per block.
#   bash scripts/headline.sh   # once: the two M²VAEs (runs/headline/vae-{1,2})
#   m2as experiment --config experiments/transfer.yaml --out runs/transfer
# Paths are relative to the working directory (the repository's root).
vaes: [runs/headline/vae-1/checkpoint.pt, runs/headline/vae-2/checkpoint.pt]
seeds: [1, 2, 3, 4, 5]
episodes: 100
split: test
baselines: [tour, greedy_stop, lookahead]
reference: i4
transfer:
  n16: [world.objects.count=16]
  n24: [world.objects.count=24]
  office: [world.map=maps/office.yaml]
settings:
  i4: {config: configs/class_kl.yaml}
  i8: {config: configs/class_kl.yaml, set: [env.candidates=8]}
  i8_turn: {config: configs/class_kl.yaml, set: [env.candidates=8, env.include_entropy=true, env.decide_in_turn=true]}
