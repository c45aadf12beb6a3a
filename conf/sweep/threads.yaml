# @package _global_
# What the torch thread count does to a run's numbers, beside what the seed does: CageMaskNN
# (multires, 10 % C_cage, PC-band) at 1 and 2 threads, each at three seeds. A run is
# deterministic for a given thread count, but another count sums in another order.
#   python train.py -m +sweep=threads [scale=smoke|medium] [seed=0,1,2]
#   python -m cagelearn.report outputs/multirun/sweep_threads/medium
defaults:
  - override /scale: smoke
  - override /task: mask
  - override /model: multires
  - override /data: pc_band

task_name: sweep_threads
tags: [sweep, threads]

resume: true                # a rerun skips finished runs and resumes killed ones (last.ckpt)

hydra:
  mode: MULTIRUN
  sweep:
    dir: ${paths.log_dir}/multirun/${task_name}/${scale_name}   # named: rerun = resume
  sweeper:
    params:
      num_threads: 1,2
      seed: 0,1,2
