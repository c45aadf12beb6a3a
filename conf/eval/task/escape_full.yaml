# python eval.py task=escape_full [task.workers=16]: the escape task with hundreds of C_cage
# configurations per object (the paper used 437-1311), parallel over worker processes.
# Every trial is watched by the three escape tests (hull, the paper's literal wording, and
# separated, docs/eval_pipeline_tasks.md): 5 x 300 x 100 = 150,000 trials of <= 10 s
# simulated; the separated test runs most of them to t_max.
defaults:
  - escape
  - _self_

setting: full
n_configs: 300
workers: 8
sample_batch: 2000
max_samples: 200000
escape_tests: [hull, literal, separated]
