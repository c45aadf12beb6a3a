# @package _global_
# The shape VAE of cage acquisition (Sec. 8.4, Table 2): its training shapes, augmentation and
# size, one run per variant of conf/vae_variant/ on the cpu-preset PC-band objects; then Table 2
# per VAE with bootstrap intervals and paired differences against Hausdorff and Hamming:
#   python train.py -m +sweep=vae scale=medium hydra/launcher=joblib hydra.launcher.n_jobs=2
#   python -m sweeps.vae_table2 outputs/multirun/sweep_vae/medium
# Every variant gets the same step budget (like the scales: a run on 240 images and one on
# 2,240 train as many steps); docs/vae.md.
defaults:
  - override /scale: smoke
  - override /model: vae

task_name: sweep_vae
tags: [sweep, vae]

resume: true                # a rerun skips finished runs and resumes killed ones (last.ckpt)

vae_scale:                  # what a scale means for the VAE (conf/scale/ budgets the caging nets)
  smoke: {steps: 500, dataset: pc_band-cpu}     # ~4 min a run at 1 thread
  medium: {steps: 1500, dataset: pc_band-cpu}   # ~10 min a run (mix_wide ~24) at 1 thread
  paper: {steps: 10000, dataset: pc_band-paper}

data:
  root: ${paths.log_dir}/datasets/${vae_scale.${scale_name}.dataset}

trainer:
  max_epochs: -1
  max_steps: ${vae_scale.${scale_name}.steps}
  val_check_interval: 100   # steps (across epochs: an epoch is 7-70 steps)
  check_val_every_n_epoch: null
  limit_train_batches: null

callbacks:
  early_stopping:
    patience: 5             # validation rounds (of 100 steps each)

hydra:
  mode: MULTIRUN
  sweep:
    dir: ${paths.log_dir}/multirun/${task_name}/${scale_name}   # named: rerun = resume
  sweeper:
    params:
      +vae_variant: shipped,objects_only,mix,mix_quarter,mix_latent32,mix_wide
