# n-step returns on the recommended class-KL team (docs/active_sensing.md#experiments): the lever of
# experiments/dqn_levers.yaml that moved the team closest to dominating sweep, over n and the
# travel cost, with the reward head (agent.reward_head) and with σ and the visit bits in the state;
# three training seeds each.
#   m2as experiment --config experiments/nstep.yaml --out runs/nstep
# Paths are relative to the working directory (the repository's root); the M²VAE is the default
# pipeline's (bash scripts/main.sh).
vae: runs/default/vae-env/checkpoint.pt
seeds: [1, 2, 3]
episodes: 200
baselines: [sweep, greedy, clairvoyant]
settings:
  nstep3_rh: {config: configs/class_kl.yaml, set: [replay.n_step=3, agent.reward_head=true]}
  nstep3_l0.5: {config: configs/class_kl.yaml, set: [replay.n_step=3, env.travel_cost=0.5]}
  nstep5: {config: configs/class_kl.yaml, set: [replay.n_step=5]}
  nstep3_rh_l0.5: {config: configs/class_kl.yaml,
                   set: [replay.n_step=3, agent.reward_head=true, env.travel_cost=0.5]}
  nstep3_state: {config: configs/class_kl.yaml,
                 set: [replay.n_step=3, env.include_sigma=true, env.include_visits=true]}
