# python eval.py task=placement|trajectory|escape|escape_check|timing|acquisition|noise [key=value ...]
# See docs/evaluation.md. Each task writes figures and results.json into its run directory.
defaults:
  - _self_
  - task: placement

seed: 0                   # every random draw of the task derives from it
num_threads: auto         # torch threads: auto = the cores this process may use (never the load); N; null = one per core
                          # (a task without networks, e.g. acquisition query=PATH, loads no torch)
device: cpu               # where the networks run: cpu or cuda
data_root: ${paths.data_dir}/pc_band   # the dataset the task draws objects and labels from
models:                   # pretrained (the shipped networks), checkpoint files or train.py run dirs
  mask: pretrained
  clearance: pretrained
  symmetry_views: null    # copies of each input both networks average over: null = their own (8 for the shipped); 1 = 8x faster, less accurate
query: null               # task=acquisition: a photo/mask, mesh, polygon or disks file to propose cages for

paths:
  root_dir: ${oc.env:PROJECT_ROOT,.}
  data_dir: ${paths.root_dir}/data
  log_dir: ${paths.root_dir}/outputs
  output_dir: ${hydra:runtime.output_dir}

hydra:
  run:
    dir: ${paths.log_dir}/hydra/eval/${hydra:runtime.choices.task}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: ${paths.log_dir}/multirun/eval/${hydra:runtime.choices.task}/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
