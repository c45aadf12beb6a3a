# @package _global_
# Overfit a few batches: the training loss should go to ~0 (a check of the model and the loss).
defaults:
  - default

trainer:
  max_epochs: 20
  overfit_batches: 3
  detect_anomaly: false
  log_every_n_steps: 1

callbacks:
  early_stopping: null    # the validation metric is meaningless here
