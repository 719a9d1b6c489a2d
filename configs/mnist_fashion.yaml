# Pretraining the M²VAE on real data: MNIST digits paired with fashion-MNIST items of the same
# class (docs/design.md#data-sets). Get the data first: scripts/get_mnist_fashion.sh
# `m2as pretrain --config configs/mnist_fashion.yaml --out runs/mnist-fashion`
seed: 1
threads: 1
data:
  dataset: mnist-fashion
  cache_dir: .cache/mnist-fashion
  fashion_dir: /usr/share/datasets/fashion-mnist
  test_fraction: 0.1
model:
  latent_dim: 2
  trunk_hidden: [256, 128]
  fusion_hidden: [64]
  decoder_hidden: [128, 256]
  fusion: m2vae          # m2vae | poe | mopoe
  weighting: derived     # derived | uniform
  alpha: 0.01
  beta_norm: 0.01
  reencode_weight: 0.0
  likelihood: {mnist: bernoulli, fashion: bernoulli}
train:
  epochs: 30
  batch_size: 128
  lr: 0.001
eval:
  elbo_samples: 4
