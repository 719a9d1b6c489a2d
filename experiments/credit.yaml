# Credit for what a robot adds (docs/active_sensing.md#credit): the coordinating team of experiments/team.yaml
# (i8_turn: every object in view, the class belief's entropy, deciding in turn; individual credit in turn) against the
# team reward's mean, the difference reward and value decomposition (VDN on the team's sum), one change each
# (docs/design.md#team-reward, #difference-reward, #vdn). Validation block, the headline's two M²VAEs, each setting
# paired with i8_turn.
#   bash scripts/headline.sh   # once: the two M²VAEs (runs/headline/vae-{1,2})
#   m2as experiment --config experiments/credit.yaml --out runs/credit --seeds 1,2
# Paths are relative to the working directory (the repository's root).
vaes: [runs/headline/vae-1/checkpoint.pt, runs/headline/vae-2/checkpoint.pt]
seeds: [1, 2, 3, 4, 5]
episodes: 200
split: validation
baselines: [sweep, tour, greedy_stop, lookahead, clairvoyant]
reference: i8_turn
settings:
  i8_turn: {config: configs/class_kl.yaml, set: [env.candidates=8, env.include_entropy=true, env.decide_in_turn=true]}
  mean: {config: configs/class_kl.yaml, set: [env.candidates=8, env.include_entropy=true, env.decide_in_turn=true,
                                              env.team_reward=mean]}
  difference: {config: configs/class_kl.yaml, set: [env.candidates=8, env.include_entropy=true, env.decide_in_turn=true,
                                                    env.team_reward=difference]}
  vdn: {config: configs/class_kl.yaml, set: [env.candidates=8, env.include_entropy=true, env.decide_in_turn=true,
                                             env.team_reward=sum, agent.vdn=true]}
