# The monitored metric and its direction come from the task group (task.monitor, task.mode).
model_checkpoint:
  _target_: lightning.pytorch.callbacks.ModelCheckpoint
  dirpath: ${paths.output_dir}/checkpoints
  filename: epoch_{epoch:03d}-step_{step:06d}
  monitor: ${task.monitor}
  mode: ${task.mode}
  save_last: true
  save_top_k: 1
  auto_insert_metric_name: false

early_stopping:
  _target_: lightning.pytorch.callbacks.EarlyStopping
  monitor: ${task.monitor}
  mode: ${task.mode}
  patience: 10            # validation rounds without improvement
  min_delta: 0.0

rich_progress_bar:
  _target_: lightning.pytorch.callbacks.RichProgressBar

lr_monitor:
  _target_: lightning.pytorch.callbacks.LearningRateMonitor
  logging_interval: epoch

throughput:               # logs perf/train_samples_per_s and perf/data_wait_fraction per epoch
  _target_: cagelearn.callbacks.TrainingThroughput
