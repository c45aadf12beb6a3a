# @package _global_
# Sweep scale "medium": the `cpu` preset datasets (as smoke) at 10x the smoke budget: 5,000
# training steps of batch 100 per run, validation every 500 steps with early stopping on it (as
# the paper), a fixed 1 torch thread per run (a run's numbers depend on its thread count, so
# the scale fixes it rather than picking it from the load; sweep_threads measures how much).
# Run two jobs side by side (hydra/launcher=joblib hydra.launcher.n_jobs=2): on 2 cores that
# trains 1.6x the samples per second of one 2-thread run. Sized so that the reproduction
# programme (docs/results/reproduction.md: every sweep at 3 seeds) fits in about 8 hours on a
# 2-core machine.
scale_name: medium           # names the sweep directory: outputs/multirun/<task_name>/medium
data:
  root: ${paths.log_dir}/datasets/${hydra:runtime.choices.data}-cpu

num_threads: 1

trainer:
  max_epochs: -1
  max_steps: 5000
  val_check_interval: 500
  check_val_every_n_epoch: null
  limit_train_batches: null

callbacks:
  early_stopping:
    patience: 4             # validation rounds (of 500 steps each)
  rich_progress_bar: null
