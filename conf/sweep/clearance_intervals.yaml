# @package _global_
# Paper Sec. 7.4, Fig. 13 (right): the final CageClearanceNN (multires, every PC-general training
# object, the scale's budget), its test MSE per Q_cl interval.
#   python train.py -m +sweep=clearance_intervals [scale=smoke|paper]
defaults:
  - override /scale: smoke
  - override /task: clearance
  - override /model: multires
  - override /data: pc_general

task_name: sweep_clearance_intervals
tags: [sweep, clearance_intervals]

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      seed: 0
