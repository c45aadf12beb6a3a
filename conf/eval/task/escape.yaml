# python eval.py task=escape (paper Sec. 8.3, Figs. 16-17): random shaking of the caging tools
# (Box2D by default, docs/physics.md); escape time and hold rate against Q_cl per object.
# The full setting: task=escape_full.
_target_: cagelearn.evaluation.escape.EscapeTask
setting: default
objects: [disk, clench, cone, balloon_animal, hook]   # the paper's five (named shapes)
n_configs: 8          # C_cage configurations per object (object centre inside the tools' hull)
trials: 100           # shaking trials per configuration (the paper's 100)
alpha: 0.05           # seconds between random steps (the paper's stride)
step: 2.0             # length of a unit step, workspace units
t_max: 10.0           # cut-off, seconds; escape times are normalised by it
substeps: null        # physics steps per stride (escape checked after each); null: the least
                      # that keeps the engine sound (Box2D: 8 at step 2)
engine: box2d         # box2d (continuous collision) or pymunk (docs/physics.md)
damping: 0.2          # fraction of the object's velocity kept per second of free motion
friction: 0.6         # object/tool friction (the tools drag the object)
independent: false    # true: every tool its own random walk (default: one walk, rigid formation)
escape_tests: [hull]  # tests watching every trial: hull (the centre of mass leaves the hull of
                      # the tool disk centres), literal (the paper's wording: every object disk
                      # outside the tools' hull), separated (the object clear of the tools: the
                      # rrt labeller's escape region); see cagelearn.simulation.trial
require_inside: true  # only configurations whose object centre starts inside the hull (hull test)
workers: 2            # processes (spawn) for the trials; 1: in this process
resume_dir: null      # a folder (e.g. outputs/escape_resume/full): each configuration's trials are
                      # kept there as they finish, and a rerun skips them (survives a kill)
sample_batch: 500     # PC-band configurations drawn and labelled per round
max_samples: 20000    # at most this many per object
use_pipeline: true    # also correlate with CageClearanceNN's Q_cl (needs the models)
