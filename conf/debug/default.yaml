# @package _global_
# Shared by the debug configs: a separate run directory, one epoch, loader in the main process.
task_name: debug

trainer:
  max_epochs: 1
  detect_anomaly: true

data:
  num_workers: 0
  pin_memory: false
