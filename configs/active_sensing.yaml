# Learning active sensing on the perceived environment (docs/design.md#perceived-environment, #dqn, #evaluation): the multi-headed DQN
# meta-agent on the M²VAE pretrained with configs/env.yaml.
#   m2as train    --config configs/active_sensing.yaml --vae runs/env-vae/checkpoint.pt --out runs/rl
#   m2as evaluate --checkpoint runs/rl/checkpoint.pt --policies dqn,random,nearest,sweep,oracle --out runs/rl/eval
# The world must be the one the M²VAE was pretrained on: the section below is a copy of
# configs/env.yaml's (the test Configs.ShippedRLConfigsShareTheEnvWorld keeps them equal).
seed: 1
threads: 1

world:
  map: ""               # ROS map_server YAML (relative paths: to the working directory); "" = procedural
  generator:            # the procedural map (used when map is "")
    width: 8.0
    height: 8.0
    resolution: 0.05
    wall_thickness: 0.1
    min_room_size: 2.5
    door_width: 0.8
    obstacles: 6
    obstacle_min_size: 0.2
    obstacle_max_size: 0.6
    round_obstacle_fraction: 0.5
    robot_radius: 0.1   # free space is kept connected for this robot
  objects:
    count: 8            # N
    size_min: 0.14      # tuned (0.12): one size, so the lidar reads shape, not size
    size_max: 0.14      # tuned (0.16); a round object's radius, an edgy one's half side is that x edgy_size_scale
    edgy_size_scale: 0.7853981633974483   # pi/4: same mean silhouette width as the circle
    object_clearance: 0.3
    wall_clearance: 0.2
    class_ids: []       # fixed class per object; [] = drawn uniformly (generate-data balances them)
    max_attempts: 2000
  robots:
    modalities: [camera, lidar, proximity]   # K = 3, one modality each
    radius: 0.1
    object_clearance: 0.2
    robot_clearance: 0.1
    max_attempts: 2000
  observation:          # where a robot senses from: standoff from the object, facing it
    standoff: 0.35      # tuned (0.6): closer, the lidar's range profile shows the shape better
    position_noise: 0.005   # tuned (0.01)
    heading_noise: 0.005    # tuned (0.01)
  sensors:
    camera:             # 1D pinhole, width px x RGB = 96 values
      width: 32
      fov: 0.5          # tuned (pi/3): every pixel on the object at the standoff
      max_range: 5.0
      shading: surface_distance # flat | surface_distance | lambert (lambert shows shape)
      attenuation: 0.15
      ambient: 0.3
      wall_colour: [0.5, 0.5, 0.5]
      background: [0.0, 0.0, 0.0]
      noise: 0.02
    lidar:              # 64 ranges / max_range
      beams: 64
      fov: 0.7          # tuned (0.5): the whole silhouette, beams beside it read 1
      max_range: 0.3    # tuned (1.0): the object's profile spans the range; walls are never in reach
      noise: 0.005      # tuned (0.01)
    proximity:          # 64 reflectivities
      beams: 64
      fov: 0.5          # tuned (pi/3): every beam on the object
      max_range: 1.5
      wall_reflectivity: 0.5
      no_hit: 0.0
      noise: 0.02
  distance_scale: 0     # path distances are divided by this (0: the map's diagonal)
  # The class table of docs/design.md#world (each of colours / materials / classes replaces the default
  # when given): each attribute is seen by exactly one modality.
  colours:
    red: [0.6, 0.4, 0.35]     # tuned ([0.85, 0.1, 0.1]): a muted red and green still 8 camera
    green: [0.45, 0.55, 0.35] # noise sd apart per channel; squared difference ~ the lidar's cube/cylinder one
    blue: [0.1, 0.2, 0.85]
    yellow: [0.9, 0.85, 0.1]
    white: [0.95, 0.95, 0.95]
  materials:
    matte: 0.45         # tuned (0.2), likewise
    shiny: 0.6          # tuned (0.9)
  classes:
    - {name: green matte cylinder, colour: green, shape: round, material: matte}  # camera alone
    - {name: red matte cube, colour: red, shape: edgy, material: matte}           # lidar alone
    - {name: red matte cylinder, colour: red, shape: round, material: matte}      # all three together
    - {name: red shiny cylinder, colour: red, shape: round, material: shiny}      # proximity alone

env:                    # the perceived environment (docs/design.md#perceived-environment)
  num_envs: 16          # worlds stepped side by side in training
  candidates: 4         # I
  include_sigma: false  # the paper's state: (mu_1..mu_I, D_1..D_I)
  include_visits: false
  include_entropy: false # each candidate's class-belief entropy (the team's belief; docs/design.md#policy-state)
  include_legs: false   # the legs between candidates, read by the set layer (docs/design.md#set-layer)
  decide_in_turn: false # robots decide in index order, seeing their teammates' choices (docs/design.md#in-turn)
  kl_direction: forward # reward KL(z_t || z_t+1)
  reward_measure: latent_kl  # the paper; class_kl: the KL of the PoI's class beliefs (docs/design.md#reward)
  travel_cost: 0.7      # lambda_d (the library default is the paper's 0); measured trade-off in docs/design.md#team-reward
  reward_scale: 1.0     # r = KL - 0.7 D
  team_reward: individual  # each robot learns from its own reward (the paper: mean; docs/design.md#team-reward)
  max_steps: 0          # 0: N + 1
  oracle_samples: 16    # simulated observations per candidate for the expected gains
  expected_reward: false  # true: reward the chosen candidate's expected gain under the belief (docs/design.md#reward)

agent:                  # docs/design.md#dqn / §9
  architecture: concat  # the paper's MLP on the whole state; equivariant: one network shared by the candidate slots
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
  fused_update: true    # the written-out update on flat buffers (docs/design.md#dqn-update); false: autograd
  reward_head: false    # equivariant + expected_reward only: Q = R^ + C^, R^ fit to every candidate's expected reward (docs/design.md#reward-head)
  reward_head_weight: 1.0   # w_R, the weight of R^'s loss
  vdn: false            # value decomposition: Q_team = sum of the robots' Qs on the team reward (needs env.team_reward sum or mean; docs/design.md#vdn)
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

curiosity:              # the intrinsic curiosity module (ICM, Pathak et al. 2017; docs/design.md#curiosity); off here
  icm: false            # add the ICM's intrinsic return to every sampled batch's rewards
  information: true     # keep the environment's information reward (false: only its travel cost; needs team_reward individual)
  input: state          # what the ICM observes: state (the policy state) | readings (the last raw reading; no M2VAE)
  end_reward: 0.0       # per PoI the class belief classifies correctly at the episode's end, to each robot's last transition
  eta: 0.3              # the normalised intrinsic reward's standard deviation (normalize), or the paper's eta
  normalize: true       # divide by the running standard deviation of the raw reward (Burda et al. 2019)
  beta: 0.2             # loss (1 - beta) inverse + beta forward (the paper)
  feature_dim: 32
  encoder_hidden: [128]
  inverse_hidden: [256]
  forward_hidden: [256]
  lr: 0.001
  batch_size: 64
  updates_per_update: 1 # ICM updates per DQN update
  grad_clip_norm: 40.0

evaluate:               # m2as evaluate (seeds from 10^9 on are never used in training)
  episodes: 200
  seed: 1000000000
  num_envs: 20
  mia_ratio: 0.95
  mia_threshold: 0.1
  gain_lattice: 144     # decisions are judged by belief gains on a 144-point lattice rule (0: oracle_samples random draws)
  gain_check: true      # and its precision: greedy on another shift of the lattice, judged by the first (docs/active_sensing.md#evaluation)
