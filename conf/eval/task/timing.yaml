# python eval.py task=timing: pipeline latency (p50/p95) and throughput, labeller time per
# configuration, beside the paper's "< 6 ms" and "minutes" (docs/eval_pipeline_tasks.md).
_target_: cagelearn.evaluation.timing.TimingTask
batch: 1000            # configurations per batch (throughput rows)
singles: 300           # single-configuration calls timed (latency p50/p95)
repeats: 5             # timed repeats per batch measurement (median)
grid_configs: 200      # test configurations timed with the grid labeller
cage_configs: 20       # C_cage configurations timed with the grid labeller
rrt_configs: 3         # configurations timed with Alg. 1 (mix and C_cage each)
rrt_iterations: 10000  # RRT cap timed; the paper's 4,000,000 is extrapolated from it
threshold: null          # p_cage threshold; null: the calibrated mask network's (chosen on val)
