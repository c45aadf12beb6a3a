# @package _global_
# mix with a 32-d latent space (the paper: 128).
defaults:
  - mix

model:
  latent_dim: 32
