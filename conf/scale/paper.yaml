# @package _global_
# Sweep scale "paper": the paper-size datasets (outputs/datasets/<dataset>-paper, made by
#   python -m data_gen dataset=pc_band preset=paper    (and dataset=pc_general)
# and the paper's budget: 250,000 iterations of batch 100, validation every 100 iterations.
# Meant for GPUs / a cluster: add trainer=gpu data.num_workers=8 and a launcher
# (hydra/launcher=submitit_slurm, see sweeps/README.md).
scale_name: paper           # names the sweep directory: outputs/multirun/<task_name>/paper
data:
  root: ${paths.log_dir}/datasets/${hydra:runtime.choices.data}-paper

trainer:
  max_epochs: -1
  max_steps: 250000
  val_check_interval: 100
  check_val_every_n_epoch: null
  limit_train_batches: null

callbacks:
  early_stopping:
    patience: 100           # validation rounds (of 100 iterations each)
  rich_progress_bar: null
