"""``python eval.py task=trajectory``: the pipeline along tool trajectories (paper Fig. 14)."""

import numpy as np
from eval_run import run_eval

from cagelearn.evaluation.scenes import named_objects
from cagelearn.evaluation.trajectory import (
    RAY_STEP,
    TrajectoryTask,
    mean_step_change,
    onset_lag,
    place_at_gap,
)
from cagelearn.geometry import clearance
from cagelearn.tools import default_tool_kinds


def test_place_at_gap_stops_at_the_gap():
    obj = np.array([[0.0, 0.0, 5.0]])
    bar = default_tool_kinds()[2]
    point = place_at_gap(obj, bar, np.pi / 2, np.array([25.0, 0.0]), np.zeros(2), gap=1.5)
    # a vertical bar coming from +x along y = 0 first touches at its middle disk: x = 5 + 2 + gap
    np.testing.assert_allclose(point, [8.5, 0.0], atol=RAY_STEP)
    assert clearance(obj, bar.disks((*point, np.pi / 2))) >= 1.5


def test_trajectories_keep_their_gaps():
    task = TrajectoryTask(steps=9, gap_far=4.0, gap_near=1.0)
    obj = named_objects(["hourglass"], 0)[0]
    for name in ("parallel", "four_tools"):
        traj = task.trajectory(name, obj)
        gaps = [clearance(obj.disks, traj.tool_disks(k)) for k in range(9)]
        assert min(gaps) > 0.9 and max(gaps) < 4.1, (name, gaps)
    four = task.trajectory("four_tools", obj)
    assert four.poses.shape == (9, 4, 3)
    gaps = [clearance(obj.disks, four.tool_disks(k)) for k in range(9)]
    assert gaps[0] > gaps[-1]  # closing in


def test_step_change_and_lag_known_answers():
    values = np.array([0.0, 1.0, 3.0, 3.0])
    assert mean_step_change(values, np.ones(4, bool)) == 1.0
    assert mean_step_change(values, np.array([True, False, True, False])) is None
    assert onset_lag(np.array([0, 0, 1, 1], bool), np.array([0, 1, 1, 0], bool)) == 1
    assert onset_lag(np.zeros(3, bool), np.ones(3, bool)) is None


def test_trajectory_task(tmp_path, tiny_checkpoints):
    r = run_eval("trajectory", tmp_path, tiny_checkpoints, "task.steps=6")
    assert set(r["trajectories"]) == {"parallel", "four_tools"}
    for row in r["trajectories"].values():
        assert row["steps"] == 6 and 0 <= row["mask_agreement"] <= 1
        assert row["p_cage_mean_step_change"] >= 0
    assert (tmp_path / "trajectory.png").stat().st_size > 10_000
