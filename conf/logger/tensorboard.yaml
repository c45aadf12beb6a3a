# tensorboard --logdir outputs/hydra/train
tensorboard:
  _target_: lightning.pytorch.loggers.TensorBoardLogger
  save_dir: ${paths.output_dir}/tensorboard/
  name: null
  version: ""
  log_graph: false
  default_hp_metric: false
  prefix: ""
