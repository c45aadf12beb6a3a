"""``python eval.py task=escape``: random shaking in pymunk against Q_cl (paper Figs. 16-17)."""

from pathlib import Path

import numpy as np
import pytest
from eval_run import run_eval

from cagelearn.evaluation.context import EvalContext
from cagelearn.evaluation.escape import EscapeTask
from cagelearn.simulation import (
    ShakeParams,
    escape_time,
    escape_times,
    hull_vertices,
    outside_hull,
    starts_inside,
)

RING = [np.array([[4.0 * np.cos(a), 4.0 * np.sin(a), 1.6]])
        for a in np.linspace(0, 2 * np.pi, 12, endpoint=False)]
"""Twelve disk tools on a circle of radius 4, gaps 2 * 4 sin(pi / 12) - 3.2 = -1.1: closed."""
DISK = np.array([[0.0, 0.0, 1.0]])


def test_hull_geometry():
    square = [(0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0)]
    assert not outside_hull((1.0, 1.0), square)
    assert outside_hull((3.0, 1.0), square) and outside_hull((1.0, -0.1), square)
    line = np.array([[-2.0, 0.0], [-1.0, 0.0], [0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    np.testing.assert_array_equal(hull_vertices(line), [[-2.0, 0.0], [2.0, 0.0]])
    assert len(hull_vertices(np.array([[0.0, 0], [1, 0], [0, 1], [0.2, 0.2]]))) == 3
    assert starts_inside(DISK, RING)
    assert not starts_inside(DISK, [np.array([[5.0, 0.0, 1.0]]), np.array([[5.0, 3.0, 1.0]])])


def test_closed_ring_never_lets_go_and_an_open_side_does():
    params = ShakeParams(t_max=1.0)
    assert escape_time(DISK, RING, params, np.random.default_rng(0)) == 1.0
    # tools all on one side: the centre is outside their hull after the first physics step
    side = [np.array([[3.0, -3.0, 1.0]]), np.array([[3.0, 3.0, 1.0]]), np.array([[6.0, 0, 1.0]])]
    assert escape_time(DISK, side, params, np.random.default_rng(0)) == pytest.approx(0.01)


def test_shaking_is_deterministic_given_the_seed():
    gate = RING[:10]  # two disks missing: a gate the disk fits through
    params = ShakeParams(t_max=3.0, step=2.0)
    a = escape_times(DISK, gate, params, [[0, k] for k in range(6)])
    b = escape_times(DISK, gate, params, [[0, k] for k in range(6)])
    np.testing.assert_array_equal(a, b)
    assert len(set(a.tolist())) > 1  # different seeds, different walks
    assert np.all((a > 0) & (a <= 3.0))


def test_bad_parameters_are_refused():
    with pytest.raises(ValueError, match="alpha"):
        ShakeParams(alpha=0.0)
    with pytest.raises(ValueError, match="damping"):
        ShakeParams(damping=1.5)


def test_escape_task_does_not_depend_on_the_workers(tmp_path, tiny_checkpoints):
    small = {"objects": ["disk"], "n_configs": 3, "trials": 4, "t_max": 1.0}
    spawned = run_eval("escape", tmp_path / "two", tiny_checkpoints, "task.workers=2",
                       *[f"task.{k}={v}".replace("'", "") for k, v in small.items()])
    row = spawned["objects"]["disk"]
    assert row["configs"] == 3 and len(row["per_config"]["mean"]) == 3
    assert all(0 < m <= 1 for m in row["per_config"]["mean"])
    assert len(row["per_config"]["q_cl_predicted"]) == 3
    assert (tmp_path / "two" / "escape.png").stat().st_size > 10_000
    context = EvalContext(out_dir=tmp_path / "one", seed=0, data_root=Path("unused"),
                          mask_model=Path("unused"), clearance_model=Path("unused"))
    context.out_dir.mkdir()
    here = EscapeTask(**small, workers=1, use_pipeline=False).run(context)["objects"]["disk"]
    assert here["per_config"]["mean"] == row["per_config"]["mean"]
    assert here["per_config"]["q_cl"] == row["per_config"]["q_cl"]
    assert here["pearson_q_cl_predicted"] is None


def test_pearson_interval_is_the_fisher_z_interval():
    from cagelearn.evaluation.escape import pearson, pearson_interval

    a = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0])
    b = np.array([2.0, 1.0, 4.0, 3.0, 7.0, 5.0, 6.0, 9.0, 10.0, 8.0])
    r = pearson(a, b)
    half = 1.959964 / np.sqrt(a.size - 3)
    low, high = pearson_interval(a, b)
    assert low == pytest.approx(np.tanh(np.arctanh(r) - half), abs=1e-6)
    assert high == pytest.approx(np.tanh(np.arctanh(r) + half), abs=1e-6)
    assert pearson_interval(a[:3], b[:3]) is None
