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
    # Box2D takes 4 physics steps per 0.05 s stride at step 1 (1.41 / 0.375 units)
    assert escape_time(DISK, side, params, np.random.default_rng(0)) == pytest.approx(0.0125)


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


def test_partial_correlation_removes_a_shared_cause():
    from cagelearn.evaluation.escape import binned_pearson, partial_pearson, pearson

    rng = np.random.default_rng(0)
    size = rng.uniform(0, 10, 400)  # a formation radius driving both
    a, b = size + rng.normal(0, 1, 400), size + rng.normal(0, 1, 400)
    assert pearson(a, b) > 0.85
    part = partial_pearson(a, b, size)
    assert abs(part["r"]) < 0.15 and part["ci95"][0] < 0 < part["ci95"][1]
    # terciles only partly control (the size still spreads within each): weaker than 0.90
    assert all(abs(row["r"]) < 0.7 and row["n"] > 100 for row in binned_pearson(a, b, size))
    c = a + 3 * b  # related beyond the shared cause
    assert partial_pearson(c, b, size)["ci95"][0] > 0.5


def test_escape_task_reports_the_simulations_error_and_hold_rates(tmp_path):
    context = EvalContext(out_dir=tmp_path, seed=0, data_root=Path("unused"),
                          mask_model=Path("unused"), clearance_model=Path("unused"))
    task = EscapeTask(objects=["disk"], n_configs=3, trials=3, t_max=1.0, workers=1,
                      use_pipeline=False, escape_tests=["hull", "literal", "separated"])
    out = task.run(context)
    row = out["objects"]["disk"]
    assert out["engine"] == "box2d" and row["overlap"]["trials"] == 9
    assert row["overlap"]["trials_over_tolerance"] == 0 and row["overlap"]["max"] < 0.05
    for test in ("hull", "literal", "separated"):
        stats = row["by_test"][test]
        held = np.array(stats["per_config"]["hold_rate"])
        assert held.shape == (3,) and np.all((held >= 0) & (held <= 1))
        assert stats["mean_hold_rate"] == pytest.approx(held.mean())
        assert len(stats["per_config"]["formation_radius"]) == 3


def test_a_killed_escape_run_resumes_from_its_kept_trials(tmp_path):
    small = {"objects": ["disk"], "n_configs": 3, "trials": 2, "t_max": 0.5, "workers": 1,
             "use_pipeline": False, "resume_dir": str(tmp_path / "kept")}

    def run(name):
        context = EvalContext(out_dir=tmp_path / name, seed=0, data_root=Path("unused"),
                              mask_model=Path("unused"), clearance_model=Path("unused"))
        context.out_dir.mkdir()
        return EscapeTask(**small).run(context)["objects"]["disk"]["per_config"]

    first = run("first")
    kept = sorted((tmp_path / "kept").glob("*.npy"))
    assert len(kept) == 3
    kept[0].write_bytes(b"half a file")  # a kill mid-write never leaves this, but a disk might
    kept[1].unlink()
    again = run("again")
    assert again == first and len(list((tmp_path / "kept").glob("*.npy"))) == 3
