# Pretraining the M²VAE on the bimodal mixture of Gaussians of the FUSION paper (docs/design.md#m2vae, #data-sets).
# `m2as pretrain --config configs/mog.yaml --out runs/mog`
seed: 1
threads: 1             # small MLPs: one thread is fastest here (2 logical CPUs = 1 core)
data:
  dataset: mog          # generated in code, no download
  samples: 60000
  test_fraction: 0.01   # 99 / 1 split as in the paper
model:
  latent_dim: 2
  trunk_hidden: [128]   # paper architecture: encoders 2 -> 128
  fusion_hidden: [64]   # fusion 2x128 -> 64
  decoder_hidden: [128] # decoders -> 128 -> 2
  fusion: m2vae         # m2vae | poe | mopoe
  weighting: derived    # derived | uniform
  alpha: 0.01
  beta_norm: 0.01
  reencode_weight: 0.0
  likelihood: {a: gaussian, b: gaussian}
train:
  epochs: 30
  batch_size: 128
  lr: 0.001
  checkpoint_every: 1
eval:
  elbo_samples: 4
