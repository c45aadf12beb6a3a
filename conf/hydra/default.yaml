run:
  dir: ${paths.log_dir}/hydra/${task_name}/${now:%Y-%m-%d_%H-%M-%S}
sweep:
  dir: ${paths.log_dir}/multirun/${task_name}/${now:%Y-%m-%d_%H-%M-%S}
  subdir: ${hydra.job.num}
job:
  chdir: false
callbacks:
  seed_list_check:        # a multirun over seed=0,1,1 is refused before any job starts
    _target_: cagelearn.hydra_callbacks.SeedListCheck
