# @package _global_
# The shape VAE at the paper's size (Sec. 8.4.1): a plain ResNet at 256x256 (patch 1, 32 stem
# channels doubling to 256), 6 + 6 residual blocks, 1024-unit FC, 128-d latent, dropout 0.2,
# Bernoulli likelihood, batch 32, half of each batch inverted; trained on the objects of the
# paper-size PC-band dataset (add data.library_shapes=N for more training shapes).
# Run: python train.py experiment=paper_vae trainer=gpu data.num_workers=4
defaults:
  - override /model: vae

tags: [paper, vae]

data:
  root: ${paths.log_dir}/datasets/pc_band-paper
  library_shapes: 0
  batch_size: 32

model:
  width: 32
  max_channels: 256
  patch: 1

trainer:
  max_epochs: 300

callbacks:
  early_stopping:
    patience: 30
