# metrics.csv in the run directory; combine with TensorBoard: logger=[tensorboard,csv]
csv:
  _target_: lightning.pytorch.loggers.CSVLogger
  save_dir: ${paths.output_dir}
  name: csv/
  version: ""
  prefix: ""
