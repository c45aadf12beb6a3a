hydra:
  runtime:
    choices:
      sweep: mask_objects
      debug: null
      experiment: null
      scale: medium_paper
      hydra: default
      paths: default
      model: multires
      callbacks: default
      logger: tensorboard
      trainer: cpu
      task: mask
      data: pc_general
      hydra/env: default
      hydra/callbacks: null
      hydra/job_logging: default
      hydra/hydra_logging: default
      hydra/hydra_help: default
      hydra/help: default
      hydra/sweeper: basic
      hydra/launcher: joblib
      hydra/output: default
  overrides:
    hydra:
    - hydra/launcher=joblib
    - hydra.launcher.n_jobs=2
    task:
    - data=pc_general
    - data.n_objects=1
    - +sweep=mask_objects
    - scale=medium_paper
    - seed=2
  job:
    num: 14
