# python train.py [data=pc_band|pc_general] [model=multires|singleres] [task=mask|clearance]
#                 [trainer=cpu|gpu|ddp] [logger=tensorboard|csv|[tensorboard,csv]]
#                 [experiment=paper_mask|paper_clearance] [debug=fast_dev_run|limit|overfit] [key=value ...]
# Order matters: later entries override earlier ones (experiment and debug come last).
defaults:
  - _self_
  - data: pc_band
  - task: mask
  - trainer: cpu
  - logger: tensorboard
  - callbacks: default
  - model: multires       # after the groups a model config may override (model=vae does)
  - paths: default
  - hydra: default
  - scale: null           # smoke | paper: dataset and budget of a sweep (sweeps/README.md)
  - optional experiment: null
  - optional debug: null

task_name: train          # names the Hydra run directory: outputs/hydra/<task_name>/...
tags: [dev]               # free-form labels, logged with the config
seed: 0                   # lightning.seed_everything(seed, workers=True); also the data split seed
ckpt_path: null           # a checkpoint to resume from exactly (model, optimizer, loops, callbacks)
init_from: null           # warm start: a checkpoint, run dir or "pretrained" whose network weights
                          # start training (a fresh optimizer at step 0: fine-tuning, annealing)
resume: false             # true (the sweeps): a run whose output dir holds metrics.json is skipped,
                          # one with checkpoints/last.ckpt resumes from it (rerun a killed sweep)
train: true               # fit the model
test: true                # then test the best checkpoint (the last weights if none was saved)
calibrate: true           # mask task: fit p_cage's calibration on the natural val split after testing
num_threads: auto         # torch threads: auto = the cores this process may use (affinity, cgroup quota; never the load); N; null = one per core
float32_matmul_precision: high   # torch.set_float32_matmul_precision, applied on CUDA machines only
