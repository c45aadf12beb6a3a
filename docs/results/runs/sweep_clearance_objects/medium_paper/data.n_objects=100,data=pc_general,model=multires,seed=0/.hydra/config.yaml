task_name: sweep_clearance_objects
tags:
- sweep
- clearance_objects
seed: 0
ckpt_path: null
resume: true
train: true
test: true
calibrate: true
num_threads: 1
float32_matmul_precision: high
data:
  _target_: cagelearn.data.datamodule.CageDataModule
  root: ${paths.log_dir}/datasets/${hydra:runtime.choices.data}-paper
  task: ${task.name}
  n_objects: 100
  cage_ratio: 0.1
  rotations: true
  eval_cage_fraction: 0.5
  batch_size: 100
  num_workers: 0
  seed: ${seed}
  pin_memory: false
task:
  name: clearance
  monitor: val/mse
  mode: min
trainer:
  _target_: lightning.pytorch.trainer.Trainer
  default_root_dir: ${paths.output_dir}
  min_epochs: 1
  max_epochs: -1
  accelerator: cpu
  devices: 1
  check_val_every_n_epoch: null
  log_every_n_steps: 10
  deterministic: true
  limit_train_batches: null
  max_steps: 5000
  val_check_interval: 500
logger:
  tensorboard:
    _target_: lightning.pytorch.loggers.TensorBoardLogger
    save_dir: ${paths.output_dir}/tensorboard/
    name: null
    version: ''
    log_graph: false
    default_hp_metric: false
    prefix: ''
callbacks:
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
    patience: 4
    min_delta: 0.0
  rich_progress_bar: null
  lr_monitor:
    _target_: lightning.pytorch.callbacks.LearningRateMonitor
    logging_interval: epoch
  throughput:
    _target_: cagelearn.callbacks.TrainingThroughput
model:
  _target_: cagelearn.models.lit.CageLitModule
  task: ${task.name}
  arch: multires
  width: 8
  dropout: 0.0
  loss: mse
  lr: 0.001
  weight_decay: 0.0
  q_scale: 0.1
  channels_last: true
  compile: false
paths:
  root_dir: ${oc.env:PROJECT_ROOT,.}
  data_dir: ${paths.root_dir}/data
  log_dir: ${paths.root_dir}/outputs
  output_dir: ${hydra:runtime.output_dir}
scale_name: medium_paper
