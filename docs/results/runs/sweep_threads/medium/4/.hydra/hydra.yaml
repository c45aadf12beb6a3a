hydra:
  runtime:
    choices:
      sweep: threads
      debug: null
      experiment: null
      scale: medium
      hydra: default
      paths: default
      model: multires
      callbacks: default
      logger: tensorboard
      trainer: cpu
      task: mask
      data: pc_band
      hydra/env: default
      hydra/callbacks: null
      hydra/job_logging: default
      hydra/hydra_logging: default
      hydra/hydra_help: default
      hydra/help: default
      hydra/sweeper: basic
      hydra/launcher: basic
      hydra/output: default
  overrides:
    hydra: []
    task:
    - num_threads=2
    - seed=1
    - +sweep=threads
    - scale=medium
  job:
    num: 4
