# @package _global_
# A real but tiny run: loggers and checkpoints work, so it exercises everything fast_dev_run skips.
defaults:
  - default

trainer:
  max_epochs: 1
  limit_train_batches: 3
  limit_val_batches: 2
  limit_test_batches: 2
  log_every_n_steps: 1
