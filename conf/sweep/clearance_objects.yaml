# @package _global_
# Paper Sec. 7.3, Figs. 12-13: CageClearanceNN trained on 1 / 10 / 100 / all training objects
# (the paper's counts that fit the cpu presets' 240; the paper adds 1000: data.n_objects=
# 1,10,100,1000,null at paper scale), multires and single-res, on PC-general and PC-band (test
# MSE on Q_cl x 0.1, also per Q_cl interval). Objects without a C_cage row are never drawn.
#   python train.py -m +sweep=clearance_objects [scale=smoke|medium|paper] [seed=0,1,2]
defaults:
  - override /scale: smoke
  - override /task: clearance

task_name: sweep_clearance_objects
tags: [sweep, clearance_objects]

resume: true                # a rerun skips finished runs and resumes killed ones (last.ckpt)

hydra:
  mode: MULTIRUN
  sweep:
    dir: ${paths.log_dir}/multirun/${task_name}/${scale_name}   # named: rerun = resume
  sweeper:
    params:
      data: pc_general,pc_band
      model: multires,singleres
      data.n_objects: 1,10,100,null
