hydra:
  runtime:
    choices:
      sweep: clearance_objects
      debug: null
      experiment: null
      scale: medium_paper
      hydra: default
      paths: default
      model: multires
      callbacks: default
      logger: tensorboard
      trainer: cpu
      task: clearance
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
    - model=multires
    - data.n_objects=1
    - +sweep=clearance_objects
    - scale=medium_paper
    - seed=2
  job:
    num: 14
