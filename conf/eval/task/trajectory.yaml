# python eval.py task=trajectory (paper Sec. 8.2, Fig. 14): predicted vs ground-truth mask and
# Q_cl along two reference trajectories of caging tools around named (novel) objects.
_target_: cagelearn.evaluation.trajectory.TrajectoryTask
scenarios:              # trajectory -> named shape (cagelearn.shapes.named_shape)
  parallel: hourglass   # two parallel long bars sweeping through the waist (the paper's object)
  four_tools: clench    # four tools closing in on the object while turning about it
steps: 80               # configurations per trajectory
gap_far: 6.0            # largest tool-object clearance along a trajectory (workspace units)
gap_near: 1.0           # smallest tool-object clearance (above the grid labeller's tolerance)
swirl: 0.8              # turn of the four tools about the object (radians)
threshold: null           # p_cage threshold; null: the calibrated mask network's (chosen on val)
