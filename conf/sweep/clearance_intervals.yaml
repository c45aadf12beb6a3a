# @package _global_
# Paper Sec. 7.4, Fig. 13 (right): the final CageClearanceNN (multires, every PC-general training
# object, the scale's budget), its test MSE per Q_cl interval.
#   python train.py -m +sweep=clearance_intervals [scale=smoke|medium|paper] [seed=0,1,2]
defaults:
  - override /scale: smoke
  - override /task: clearance
  - override /model: multires
  - override /data: pc_general

task_name: sweep_clearance_intervals
tags: [sweep, clearance_intervals]

resume: true                # a rerun skips finished runs and resumes killed ones (last.ckpt)

hydra:
  mode: MULTIRUN
  sweep:
    dir: ${paths.log_dir}/multirun/${task_name}/${scale_name}   # named: rerun = resume
  sweeper:
    params:
      seed: 0
