# The learnt teams of issue 10 (docs/active_sensing.md#experiments): the paper's latent-KL team and the
# recommended class-KL team over travel costs λ_d (the accuracy-travel trade-off), the class-KL
# team with the paper's concatenated network, and with the reward head (agent.reward_head) over
# three travel costs; three training seeds each. All with one-step returns (replay.n_step=1, which
# configs/class_kl.yaml had before n-step returns were measured best: experiments/nstep.yaml).
#   m2as experiment --config experiments/learnt_team.yaml --out runs/learnt_team
# Paths are relative to the working directory (the repository's root); the M²VAE is the default
# pipeline's (bash scripts/main.sh).
vae: runs/default/vae-env/checkpoint.pt
seeds: [1, 2, 3]
episodes: 200
baselines: [random, nearest, sweep, greedy, oracle, clairvoyant]
settings:
  latent_kl: {config: configs/active_sensing.yaml}
  class_kl_concat: {config: configs/active_sensing.yaml,
                    set: [env.reward_measure=class_kl, env.expected_reward=true]}
  class_kl_l0: {config: configs/class_kl.yaml, set: [replay.n_step=1, env.travel_cost=0.0]}
  class_kl_l0.2: {config: configs/class_kl.yaml, set: [replay.n_step=1, env.travel_cost=0.2]}
  class_kl_l0.4: {config: configs/class_kl.yaml, set: [replay.n_step=1, env.travel_cost=0.4]}
  class_kl: {config: configs/class_kl.yaml, set: [replay.n_step=1]}
  class_kl_l1.0: {config: configs/class_kl.yaml, set: [replay.n_step=1, env.travel_cost=1.0]}
  class_kl_l1.5: {config: configs/class_kl.yaml, set: [replay.n_step=1, env.travel_cost=1.5]}
  class_kl_l2.0: {config: configs/class_kl.yaml, set: [replay.n_step=1, env.travel_cost=2.0]}
  class_kl_rh_l0.4: {config: configs/class_kl.yaml, set: [replay.n_step=1, env.travel_cost=0.4, agent.reward_head=true]}
  class_kl_rh: {config: configs/class_kl.yaml, set: [replay.n_step=1, agent.reward_head=true]}
  class_kl_rh_l1.0: {config: configs/class_kl.yaml, set: [replay.n_step=1, env.travel_cost=1.0, agent.reward_head=true]}
