# @package _global_
# The shape VAE of the paper's cage acquisition (Sec. 8.4.1) on object images: selects the data,
# task of the VAE and its run length too. CPU size (trains in minutes on 2 cores); the paper size is
# experiment=paper_vae. Run: python train.py model=vae [data.root=outputs/datasets/pc_band-cpu]
defaults:
  - override /data: objects
  - override /task: vae
  - _self_

model:
  _target_: cagelearn.models.vae.VAELitModule
  task: ${task.name}
  width: 8                # stem channels, doubling per residual block up to max_channels
  max_channels: 64
  patch: 4                # the stem folds 4x4 pixel patches into channels (paper size: 1)
  latent_dim: 128         # the paper
  fc_dim: 1024            # the paper
  dropout: 0.2            # the paper
  image_size: ${data.image_size}
  beta: 1.0               # weight of the KL term
  lr: 1.0e-3              # Adam
  weight_decay: 0.0

trainer:                  # the CPU run: ~10 minutes here (docs/vae.md)
  max_epochs: 20
  limit_train_batches: null
