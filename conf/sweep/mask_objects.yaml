# @package _global_
# Paper Sec. 7.2, Table 1, Fig. 11: CageMaskNN (multires, 10 % C_cage) trained on 1 / 10 / 100 /
# all training objects of PC-general and of PC-band (null = all: 240 at smoke scale; the paper
# used 1000 of PC-general and all 617 of PC-band: add hydra.sweeper.params.data.n_objects=1,10,100,1000).
#   python train.py -m +sweep=mask_objects [scale=smoke|medium|paper] [seed=0,1,2]
defaults:
  - override /scale: smoke
  - override /task: mask
  - override /model: multires

task_name: sweep_mask_objects
tags: [sweep, mask_objects]

resume: true                # a rerun skips finished runs and resumes killed ones (last.ckpt)

hydra:
  mode: MULTIRUN
  sweep:
    dir: ${paths.log_dir}/multirun/${task_name}/${scale_name}   # named: rerun = resume
  sweeper:
    params:
      data: pc_general,pc_band
      data.n_objects: 1,10,100,null
