# The 2D environment of docs/design.md#world and the M²VAE pretrained on its readings (docs/design.md#m2vae, #data-sets `env`).
# One file for the whole pretraining stage; each command reads its sections:
#   m2as render-world  --config configs/env.yaml --seed 7 --out world.png        (world)
#   m2as generate-data --config configs/env.yaml --out data/env                 (world, data)
#   m2as pretrain      --config configs/env.yaml --set data.dir=data/env --out runs/env
#                                                  (seed, threads, data, model, train, eval;
#                                                   it ignores world and data.generate)
# Every world key is written out; angles in radians, lengths in metres. Values marked
# "tuned" differ from envs::WorldOptions' defaults: they make docs/design.md#world's identifiability show in
# a 2-D latent space (docs/m2vae.md#tuned-world): every sensor looks at the object only (no
# background to model), and the three attributes differ by similar amounts in squared error
# (the Gaussian likelihood sums squared errors, so a colour contrast 100x the lidar's shape
# contrast would leave shape out of the latent space).
seed: 1
threads: 1              # small MLPs: one thread is fastest here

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

data:
  dataset: env          # pretrain reads train.pt / test.pt from data.dir (--set data.dir=...)
  samples: 30000        # generate-data: train + test
  test_fraction: 0.1    # test readings come from worlds train does not see
  generate:             # read by generate-data only
    worlds: 50          # random worlds the samples are drawn from (600 samples each: building
                        # a world costs about as much as 500 samples)
    balanced: true      # equal class shares (class ids round-robin over each world's objects)
    max_world_failures: 20

model:                  # docs/design.md#m2vae architecture
  latent_dim: 2
  trunk_hidden: [256, 128]
  fusion_hidden: [64]
  decoder_hidden: [128, 256]
  fusion: m2vae
  weighting: derived
  alpha: 0.03          # mog's 0.01 left the lidar encoder's cylinders between the cube and
                        # cylinder clusters on some data draws; 0.03 aligned them on every draw tried
  beta_norm: 0.001     # lower than mog's 0.01: the shape contrast is small, encoding it must stay cheap
  reencode_weight: 0.0
  likelihood: {camera: gaussian, lidar: gaussian, proximity: gaussian}
train:
  epochs: 30
  batch_size: 128
  lr: 0.001
  checkpoint_every: 5
eval:
  elbo_samples: 4
