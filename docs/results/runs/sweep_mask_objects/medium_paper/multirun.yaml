# the jobs of a train.py multirun (sweeps.archive)
