# The coordinating team on the test block (docs/active_sensing.md#team-levers): the lever that the validation block
# of experiments/team.yaml showed (every object in view, the class belief's entropy and deciding in turn: i8_turn)
# against the recommended team (configs/class_kl.yaml), 2 M²VAEs × 5 training seeds, paired run by run, and each
# against the strongest baselines of its own state (at I = 8 the baselines see every object too).
#   bash scripts/headline.sh   # once: the two M²VAEs (runs/headline/vae-{1,2})
#   m2as experiment --config experiments/team_test.yaml --out runs/team_test
# Paths are relative to the working directory (the repository's root).
vaes: [runs/headline/vae-1/checkpoint.pt, runs/headline/vae-2/checkpoint.pt]
seeds: [1, 2, 3, 4, 5]
episodes: 200
split: test
baselines: [sweep, tour, greedy_stop, lookahead, clairvoyant]
reference: i4
settings:
  i4: {config: configs/class_kl.yaml}
  i8_turn: {config: configs/class_kl.yaml, set: [env.candidates=8, env.include_entropy=true, env.decide_in_turn=true]}
