# @package _global_
# Paper Sec. 7.1, Fig. 10: CageMaskNN trained at 5 / 10 / 15 / 20 % C_cage, multires and
# single-res (the paper ran single-res at 10 % only; the grid here runs both at every ratio).
#   python train.py -m +sweep=cage_ratio [scale=smoke|medium|paper] [seed=0,1,2] [hydra/launcher=joblib]
#   python -m cagelearn.report outputs/multirun/sweep_cage_ratio/smoke
defaults:
  - override /scale: smoke
  - override /task: mask
  - override /data: pc_band

task_name: sweep_cage_ratio
tags: [sweep, cage_ratio]

resume: true                # a rerun skips finished runs and resumes killed ones (last.ckpt)

hydra:
  mode: MULTIRUN
  sweep:
    dir: ${paths.log_dir}/multirun/${task_name}/${scale_name}   # named: rerun = resume
  sweeper:
    params:
      model: multires,singleres
      data.cage_ratio: 0.05,0.1,0.15,0.2
