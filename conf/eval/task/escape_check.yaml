# python eval.py task=escape_check (issue #13): why the escape time of task=escape does not fall
# with Q_cl for some objects (the clench). Tests the escape test (hull vs separated), physics
# penetration, the labels (rrt re-labelling) and shows the fastest escapes; see
# cagelearn/evaluation/escape_check.py. Writes escape_check.json, escape_check.png and
# escape_check_fastest_<test>.png. A physics knob: task.knob_substeps=20 (or task.knob_step=1.0).
_target_: cagelearn.evaluation.escape_check.EscapeCheckTask
setting: check
objects: [clench]     # named shapes
n_configs: 60         # C_cage configurations per object (escape.find_cages, task=escape's streams)
trials: 30            # shaking trials per configuration
alpha: 0.05           # seconds between random steps; the rest of the simulation as task=escape
step: 2.0
t_max: 10.0
substeps: null
engine: box2d
damping: 0.2
friction: 0.6
independent: false
workers: 2            # processes (spawn) for the trials; 1: in this process
sample_batch: 500
max_samples: 20000
require_inside: false # true: only configurations starting inside the tools' hull (task=escape's set)
rrt_configs: 20       # configurations re-labelled by the rrt labeller (Alg. 1); 0: none
rrt_iterations: 10000 # its RRT cap per escape query
rrt_tol: 0.05         # its bisection tolerance on Q_cl, workspace units
fastest: 6            # fastest escaping trials shown per escape test
penetration_tol: 0.02 # bisection tolerance of the overlap a complete cage's escape needs, units
knob_substeps: null   # set (e.g. 20): every trial again with this many physics steps per stride
knob_step: null       # set (e.g. 1.0): every trial again with this step length
