# @package _global_
# CageMaskNN as in the paper (Sec. VI-A): multi-resolution, MSE on the sigmoid output, Adam,
# batch size 100, 10 % C_cage in training, 250 000 iterations, validation every 100 iterations.
# Needs the paper-size dataset (3.79 M configurations), made by
#   python -m data_gen dataset=pc_band preset=paper out_dir=outputs/datasets/pc_band-paper
# Run: python train.py experiment=paper_mask trainer=gpu data.num_workers=8
# (data=pc_general with data.root=outputs/datasets/pc_general-paper for PC-general)
defaults:
  - override /data: pc_band
  - override /model: multires
  - override /task: mask

tags: [paper, mask]

data:
  root: ${paths.log_dir}/datasets/pc_band-paper
  cage_ratio: 0.1
  rotations: true
  batch_size: 100

model:
  loss: mse
  lr: 1.0e-3

trainer:
  max_epochs: -1
  max_steps: 250000
  val_check_interval: 100
  check_val_every_n_epoch: null
  limit_train_batches: null

callbacks:
  early_stopping:
    patience: 100           # validation rounds (of 100 iterations each)
