# The reinforcement-learning levers of issue 10 on the recommended class-KL team (docs/active_sensing.md#experiments):
# n-step returns, prioritised replay, σ and the visit bits in the state, and a
# finely sampled learning curve (an evaluation every second round, the first before any update),
# and the ceiling of the most-informative share: no travel cost and no bootstrapping (γ = 0, a bandit),
# with and without the reward head (agent.reward_head), and the reward head without travel cost.
# Each lever on one-step returns (replay.n_step=1) but the n-step one.
#   m2as experiment --config experiments/dqn_levers.yaml --out runs/dqn_levers
# Paths are relative to the working directory (the repository's root); the M²VAE is the default
# pipeline's (bash scripts/main.sh).
vae: runs/default/vae-env/checkpoint.pt
seeds: [1, 2, 3]
episodes: 200
baselines: [sweep, greedy]
settings:
  class_kl_curve: {config: configs/class_kl.yaml, set: [replay.n_step=1, train.eval_every=2]}
  class_kl_nstep3: {config: configs/class_kl.yaml, set: [replay.n_step=3]}
  class_kl_per: {config: configs/class_kl.yaml, set: [replay.n_step=1, replay.prioritized=true]}
  class_kl_state: {config: configs/class_kl.yaml, set: [replay.n_step=1, env.include_sigma=true, env.include_visits=true]}
  class_kl_rh_bandit: {config: configs/class_kl.yaml,
                       set: [replay.n_step=1, env.travel_cost=0.0, agent.gamma=0.0, agent.reward_head=true]}
  class_kl_rh_l0: {config: configs/class_kl.yaml, set: [replay.n_step=1, env.travel_cost=0.0, agent.reward_head=true]}
  class_kl_bandit: {config: configs/class_kl.yaml, set: [replay.n_step=1, env.travel_cost=0.0, agent.gamma=0.0]}
