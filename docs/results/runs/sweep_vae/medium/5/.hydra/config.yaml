task_name: sweep_vae
tags:
- sweep
- vae
seed: 0
ckpt_path: null
resume: true
train: true
test: true
calibrate: true
num_threads: 1
float32_matmul_precision: high
data:
  _target_: cagelearn.data.object_images.ObjectImageDataModule
  root: ${paths.log_dir}/datasets/${vae_scale.${scale_name}.dataset}
  library_shapes: 2000
  library_seed: 1000
  library_mix: dataset
  cache_dir: ${paths.log_dir}/cache/vae_shapes
  image_size: 256
  augmentation: rotate
  invert: true
  batch_size: 32
  num_workers: 0
  seed: ${seed}
  pin_memory: false
task:
  name: vae
  monitor: val/loss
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
  max_steps: ${vae_scale.${scale_name}.steps}
  val_check_interval: 100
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
    patience: 5
    min_delta: 0.0
  rich_progress_bar: null
  lr_monitor:
    _target_: lightning.pytorch.callbacks.LearningRateMonitor
    logging_interval: epoch
  throughput:
    _target_: cagelearn.callbacks.TrainingThroughput
model:
  _target_: cagelearn.models.vae.VAELitModule
  task: ${task.name}
  width: 16
  max_channels: 128
  patch: 4
  latent_dim: 128
  fc_dim: 1024
  dropout: 0.2
  image_size: ${data.image_size}
  beta: 1.0
  lr: 0.001
  weight_decay: 0.0
paths:
  root_dir: ${oc.env:PROJECT_ROOT,.}
  data_dir: ${paths.root_dir}/data
  log_dir: ${paths.root_dir}/outputs
  output_dir: ${hydra:runtime.output_dir}
scale_name: medium
vae_scale:
  smoke:
    steps: 500
    dataset: pc_band-cpu
  medium:
    steps: 1500
    dataset: pc_band-cpu
  paper:
    steps: 10000
    dataset: pc_band-paper
