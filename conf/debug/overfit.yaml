# @package _global_
# Overfit a few batches: the training loss should go to ~0 (a check of the model and the loss).
# Use it with task=clearance: Lightning turns shuffling off here, and the first batches of the
# mask training set hold no C_cage item (the DataModule lists the C_cage copies last), so on the
# mask task the fit is trivially "always 0".
defaults:
  - default

trainer:
  max_epochs: 20
  overfit_batches: 3
  detect_anomaly: false
  log_every_n_steps: 1

callbacks:
  early_stopping: null    # the validation metric is meaningless here
