# @package _global_
# One training, validation and test batch; no checkpoints, loggers write nothing (Lightning).
defaults:
  - default

trainer:
  fast_dev_run: true
