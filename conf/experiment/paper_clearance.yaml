# @package _global_
# CageClearanceNN as in the paper (Sec. VI-B): trained on C_cage configurations only, on
# Q_cl * 0.1, MSE loss, Adam, batch size 100. Dataset as for paper_mask.yaml.
# Run: python train.py experiment=paper_clearance trainer=gpu data.num_workers=8
defaults:
  - override /data: pc_band
  - override /model: multires
  - override /task: clearance

tags: [paper, clearance]

data:
  root: ${paths.log_dir}/datasets/pc_band-paper
  rotations: true
  batch_size: 100

model:
  q_scale: 0.1
  lr: 1.0e-3

trainer:
  max_epochs: -1
  max_steps: 250000
  val_check_interval: 100
  check_val_every_n_epoch: null
  limit_train_batches: null

callbacks:
  early_stopping:
    patience: 100
