# The recommended team (configs/team.yaml) on the distractor world of configs/env_distractor.yaml
# (docs/design.md#distractor), with an M²VAE pretrained on that world.
#   m2as train --config configs/team_distractor.yaml --vae runs/distractor/vae-1/checkpoint.pt --out runs/team_distractor
# Every key not below is team.yaml's; the world is env_distractor.yaml's (Configs.ShippedRLConfigsShareTheEnvWorld).
base: team.yaml

world:
  materials:
    matte: 0.45
    shiny: 0.6
    noise: {reflectivity: 0.525, spread: 0.225}   # [0.3, 0.75], drawn once per reading
  classes:
    - {name: green matte cylinder, colour: green, shape: round, material: matte}  # camera alone
    - {name: red matte cube, colour: red, shape: edgy, material: matte}           # lidar alone
    - {name: red matte cylinder, colour: red, shape: round, material: matte}      # all three together
    - {name: red shiny cylinder, colour: red, shape: round, material: shiny}      # camera and proximity (not blue)
    - {name: blue noisy cylinder, colour: blue, shape: round, material: noise}    # the distractor: camera alone
