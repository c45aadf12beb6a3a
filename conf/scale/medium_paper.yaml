# @package _global_
# Sweep scale "medium_paper": the medium budget (5,000 steps of batch 100, 1 thread, validation
# every 500 steps, early stopping) on the paper-size datasets (outputs/datasets/<dataset>-paper,
# `python -m data_gen dataset=pc_band preset=paper` and `dataset=pc_general`), for the object-count
# sweeps at the paper's counts. PC-general and PC-band need different count lists (1000 exceeds
# PC-band's 617 training objects), so they run as two multiruns into one folder, whose jobs are
# named by their overrides (not numbered) and so never clash; a rerun resumes each by name:
#   python train.py -m +sweep=clearance_objects scale=medium_paper seed=0,1,2 data=pc_general \
#       data.n_objects=1000,null,100,10,1 hydra/launcher=joblib hydra.launcher.n_jobs=2
#   python train.py -m +sweep=clearance_objects scale=medium_paper seed=0,1,2 data=pc_band \
#       hydra/launcher=joblib hydra.launcher.n_jobs=2
defaults:
  - medium
  - _self_

scale_name: medium_paper     # names the sweep directory: outputs/multirun/<task_name>/medium_paper
data:
  root: ${paths.log_dir}/datasets/${hydra:runtime.choices.data}-paper

hydra:
  sweep:
    subdir: ${hydra.job.override_dirname}
  job:
    config:
      override_dirname:
        exclude_keys: [sweep, +sweep, scale, hydra/launcher, hydra.launcher.n_jobs]
