# The distractor world (docs/design.md#distractor): configs/env.yaml's world with a fifth class, a blue cylinder
# whose material is noise. Each reading draws its reflectivity from [0.3, 0.75], which covers matte's 0.45 and
# shiny's 0.6, so the proximity sensor tells nothing about it and makes a shiny reading ambiguous; only its colour
# identifies it. A consistent class belief learns nothing more about it once the camera has seen it; a
# prediction-error reward keeps paying for its readings (the "noisy TV" of curiosity: Burda et al. 2019).
#   m2as generate-data --config configs/env_distractor.yaml --out runs/distractor/data
#   m2as pretrain --config configs/env_distractor.yaml --set data.dir=runs/distractor/data --out runs/distractor/vae-1
# Every key not below is env.yaml's; configs/team_distractor.yaml trains on the same world.
base: env.yaml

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
