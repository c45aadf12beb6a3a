# @package _global_
# Sweep scale "smoke": the `cpu` preset datasets (300 objects x 5,000 configurations, made by
#   python -m data_gen dataset=pc_band preset=cpu    (and dataset=pc_general)
# into outputs/datasets/<dataset>-cpu) and 500 training steps of batch 100 per run (whatever
# the training set's size: runs on 1 object and on all get the same budget), validation every
# 100 steps, so that each sweep of sweeps/README.md finishes in <= 30 minutes on a 2-core CPU.
scale_name: smoke           # names the sweep directory: outputs/multirun/<task_name>/smoke
data:
  root: ${paths.log_dir}/datasets/${hydra:runtime.choices.data}-cpu

trainer:
  max_epochs: -1
  max_steps: 500
  val_check_interval: 100
  check_val_every_n_epoch: null
  limit_train_batches: null

callbacks:
  rich_progress_bar: null   # plain logs: the runs of a sweep print one after another
