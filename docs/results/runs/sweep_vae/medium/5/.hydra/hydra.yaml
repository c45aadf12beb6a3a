hydra:
  runtime:
    choices:
      sweep: vae
      vae_variant: mix_wide
      debug: null
      experiment: null
      scale: medium
      hydra: default
      paths: default
      model: vae
      callbacks: default
      logger: tensorboard
      trainer: cpu
      task: vae
      data: objects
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
    - +vae_variant=mix_wide
    - +sweep=vae
    - scale=medium
  job:
    num: 5
