# Learning active sensing on the perceived environment (SPEC §5-§7): the multi-headed DQN
# meta-agent on the M²VAE pretrained with configs/env.yaml.
#   m2as train    --config configs/active_sensing.yaml --vae runs/env-vae/checkpoint.pt --out runs/rl
#   m2as evaluate --checkpoint runs/rl/checkpoint.pt --policies dqn,random,nearest,sweep,oracle --out runs/rl/eval
# The world must be the one the M²VAE was pretrained on: the keys below are those of
# configs/env.yaml's world section (unset keys take the same defaults).
seed: 1
threads: 1

world:
  objects: {count: 8}                        # N
  robots: {modalities: [camera, lidar, proximity]}   # K = 3

env:                    # the perceived environment (SPEC §5)
  num_envs: 16          # worlds stepped side by side in training
  candidates: 4         # I
  include_sigma: false  # the paper's state: (mu_1..mu_I, D_1..D_I)
  include_visits: false
  kl_direction: forward # reward KL(z_t || z_t+1)
  travel_cost: 5.0      # lambda_d (the library default is the paper's 0; without it every
                        # observation pays, so the learnt team sweeps everything)
  reward_scale: 0.2     # r = 0.2 KL - 5 D
  team_reward: mean
  max_steps: 0          # 0: N + 1
  oracle_samples: 16    # simulated observations per candidate for the expected gains

agent:                  # SPEC §6 / §9
  trunk_hidden: [128, 128]
  head_hidden: [64]
  gamma: 0.95
  lr: 0.001
  batch_size: 64
  double_dqn: true
  target_update: hard
  target_update_every: 500
  tau: 0.005
  huber_delta: 1.0
  grad_clip_norm: 10.0
  epsilon: {start: 1.0, end: 0.02, steps: 30000, decay: linear}

replay:
  capacity: 100000
  prioritized: false
  alpha: 0.6
  beta_start: 0.4
  beta_end: 1.0
  n_step: 1

train:
  rounds: 150           # each round: every world plays one episode
  learning_starts: 1000 # transitions before the first update
  updates_per_step: 4
  eval_every: 10
  eval_episodes: 32
  checkpoint_every: 10

evaluate:               # m2as evaluate (seeds from 10^9 on are never used in training)
  episodes: 200
  seed: 1000000000
  num_envs: 20
  mia_ratio: 0.95
  mia_threshold: 0.1
