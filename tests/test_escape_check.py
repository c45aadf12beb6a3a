"""``python eval.py task=escape_check`` and the simulation's escape tests and penetration."""

import json
from pathlib import Path

import numpy as np
import pytest
from eval_run import run_eval

from cagelearn.caging.grid import GridObject
from cagelearn.evaluation.context import EvalContext
from cagelearn.evaluation.escape import EscapeTask
from cagelearn.evaluation.escape_check import (
    EscapeCheckTask,
    escape_summary,
    required_penetration,
    rrt_sample,
)
from cagelearn.simulation import ShakeParams, escape_time, penetration, shake_trial

RING = [np.array([[4.0 * np.cos(a), 4.0 * np.sin(a), 1.6]])
        for a in np.linspace(0, 2 * np.pi, 12, endpoint=False)]
"""Twelve disk tools on a circle of radius 4, overlapping: closed around a unit disk."""
DISK = np.array([[0.0, 0.0, 1.0]])
FIRST_STEP = 0.05 / 4
"""The first physics step at step 1: Box2D takes 4 per 0.05 s stride (1.41 / 0.375 units)."""


def _context(out: Path) -> EvalContext:
    out.mkdir()
    return EvalContext(out_dir=out, seed=0, data_root=Path("unused"),
                       mask_model=Path("unused"), clearance_model=Path("unused"))


def test_penetration_of_disk_pairs():
    assert penetration(DISK, np.array([[3.0, 0.0, 1.0], [0.0, -2.5, 1.0]])) == (0.0, 0.0)
    depth, relative = penetration(DISK, np.array([[1.5, 0.0, 1.0], [9.0, 0.0, 1.0]]))
    assert depth == pytest.approx(0.5) and relative == pytest.approx(0.5)
    depth, relative = penetration(DISK, np.array([[0.0, 2.5, 2.0]]))  # relative to radius 1
    assert depth == pytest.approx(0.5) and relative == pytest.approx(0.5)
    assert penetration(DISK, np.array([[0.0, 0.0, 2.0]])) == pytest.approx((3.0, 3.0))


def test_a_closed_ring_holds_under_both_tests():
    params = ShakeParams(t_max=1.0)
    rec = shake_trial(DISK, RING, params, np.random.default_rng(0))
    assert rec.escape_s == {"hull": 1.0, "literal": 1.0, "separated": 1.0}
    assert all(0.0 <= d < 1.0 for d in rec.penetration.values())  # pushed, not through
    for test in ("hull", "literal", "separated"):
        p = ShakeParams(t_max=1.0, escape_test=test)
        assert escape_time(DISK, RING, p, np.random.default_rng(0)) == 1.0


def test_no_tools_nearby_escapes_at_once_under_both_tests():
    far = [np.array([[40.0, -3.0, 1.0]]), np.array([[40.0, 3.0, 1.0]]),
           np.array([[43.0, 0.0, 1.0]])]
    rec = shake_trial(DISK, far, ShakeParams(t_max=1.0), np.random.default_rng(0))
    assert rec.escape_s["hull"] == pytest.approx(FIRST_STEP)
    assert rec.escape_s["separated"] == pytest.approx(FIRST_STEP)
    assert rec.penetration == {"hull": 0.0, "literal": 0.0, "separated": 0.0}
    p = ShakeParams(t_max=1.0, escape_test="separated")
    assert escape_time(DISK, far, p, np.random.default_rng(0)) == pytest.approx(FIRST_STEP)


def test_separated_is_stricter_and_the_tests_do_not_change_the_physics():
    side = [np.array([[3.0, -3.0, 1.0]]), np.array([[3.0, 3.0, 1.0]]), np.array([[6.0, 0, 1.0]])]
    rec = shake_trial(DISK, side, ShakeParams(t_max=1.0), np.random.default_rng(0))
    assert rec.escape_s["hull"] == pytest.approx(FIRST_STEP)
    assert rec.escape_s["separated"] > FIRST_STEP
    gate = RING[:10]  # two disks missing: a gate the disk fits through
    params = ShakeParams(t_max=3.0, step=2.0)
    for k in range(4):
        both = shake_trial(DISK, gate, params, np.random.default_rng([0, k]), snapshots=True)
        assert both.escape_s["hull"] <= both.escape_s["separated"]
        for test in ("hull", "literal", "separated"):
            alone = escape_time(DISK, gate, ShakeParams(t_max=3.0, step=2.0, escape_test=test),
                                np.random.default_rng([0, k]))
            assert alone == both.escape_s[test]
        start = both.scenes["start"]
        obj, tools = start.in_tools_frame()
        np.testing.assert_allclose(obj, DISK)
        np.testing.assert_allclose(tools, np.concatenate(gate))
        np.testing.assert_allclose(both.path[0], [0.0, 0.0, 0.0])
        assert both.penetration["hull"] <= both.penetration["separated"]


def test_bad_escape_test_is_refused():
    with pytest.raises(ValueError, match="escape_test"):
        ShakeParams(escape_test="outside")
    with pytest.raises(ValueError, match="tests"):
        shake_trial(DISK, RING, ShakeParams(), np.random.default_rng(0), tests=("box",))


def test_required_penetration_of_a_ring_gate():
    # 12 tools of radius 1.5 on a circle of radius 8: neighbours 2 * 8 sin(pi / 12) = 4.141
    # apart, a gap of 1.141 for a disk of diameter 2: it escapes once the radii shrink by
    # (2 - 1.141) / 2 = 0.429
    ring = np.array([[8.0 * np.cos(a), 8.0 * np.sin(a), 1.5]
                     for a in np.linspace(0, 2 * np.pi, 12, endpoint=False)])
    grid = GridObject(DISK, cells_per_radius=16)
    assert grid.label(ring).complete_cage
    delta, found = required_penetration(grid, ring, high=1.2, tol=0.01)
    gap = 2 * 8 * np.sin(np.pi / 12) - 3.0
    assert found and delta == pytest.approx((2 - gap) / 2, abs=2 * grid.resolution.tolerance)
    assert required_penetration(grid, ring, high=0.2, tol=0.01) == (0.2, False)


def test_rrt_sample_takes_the_fastest_complete_cages_first():
    q = np.array([0.0, 0.5, 0.0, 1.0, 0.0, 2.0, 3.0])
    mean = np.array([9.0, 1.0, 2.0, 1.0, 5.0, 1.0, 1.0])
    sample = rrt_sample(q, mean, 4, np.random.default_rng(0))
    assert sample[:2] == [2, 4] and len(set(sample)) == 4
    assert set(sample[2:]) <= {0, 1, 3, 5, 6}
    assert sorted(rrt_sample(q, mean, 10, np.random.default_rng(0))) == list(range(7))


def test_stats_split_complete_and_partial_cages():
    norm = np.array([[1.0, 1.0], [0.5, 1.0], [0.2, 0.4], [0.1, 0.1], [0.05, 0.05]])
    q = np.array([0.0, 0.0, 1.0, 2.0, 3.0])
    stats = escape_summary(norm, q, q + 1.0)
    assert stats["complete"] == {"configs": 2, "mean_escape_normalised": 0.875,
                                 "escaped_fraction": 0.25}
    assert stats["partial"]["configs"] == 3 and stats["partial"]["escaped_fraction"] == 1.0
    assert stats["pearson_q_cl"] < -0.8 and stats["pearson_q_cl_partial"] < -0.8
    assert stats["escaped_fraction"] == pytest.approx(7 / 10)


def test_hull_times_are_task_escape_times(tmp_path):
    small = {"objects": ["disk"], "n_configs": 3, "trials": 3, "t_max": 1.0, "workers": 1}
    escape = EscapeTask(**small, use_pipeline=False).run(_context(tmp_path / "escape"))
    check = EscapeCheckTask(**small, require_inside=True, rrt_configs=0, fastest=0).run(
        _context(tmp_path / "check"))
    row = check["objects"]["disk"]
    hull = np.array(row["per_trial"]["escape_s_hull"]) / 1.0  # t_max 1 s
    expected = escape["objects"]["disk"]["per_config"]
    np.testing.assert_array_equal(hull.mean(axis=1), expected["mean"])
    assert row["per_config"]["q_cl"] == expected["q_cl"]
    assert all(row["per_config"]["starts_inside"])


def test_escape_check_task_runs_through_eval(tmp_path):
    out = tmp_path / "run"
    results = run_eval("escape_check", out, None, "task.n_configs=5", "task.trials=2",
                       "task.t_max=1.0", "task.rrt_configs=2", "task.rrt_iterations=300",
                       "task.fastest=2", "task.workers=1", "task.knob_substeps=10")
    run = {k: results.pop(k) for k in ("run/wall_s", "run/num_threads")}  # eval.py's record
    assert json.loads((out / "escape_check.json").read_text()) == results
    assert run["run/num_threads"] >= 1 and run["run/wall_s"] > 0
    row = results["objects"]["clench"]
    assert row["configs"] == 5 and np.array(row["per_trial"]["escape_s_hull"]).shape == (5, 2)
    for test in ("hull", "separated", "separated_all"):
        assert {"pearson_q_cl", "pearson_q_cl_ci95", "complete", "partial"} <= set(
            row["tests"][test])
    assert row["tests"]["separated_all"]["configs"] == 5
    assert row["rrt"]["configs"] == 2 and len(row["rrt"]["per_config"]) == 2
    assert row["knob"]["params"]["substeps"] == 10
    sep = np.array(row["per_trial"]["escape_s_separated"])
    assert np.all(np.array(row["per_trial"]["escape_s_hull"]) <= sep)
    assert (out / "escape_check.png").stat().st_size > 10_000
    for name in results["figures"]:
        assert (out / name).is_file()


def test_task_escape_watches_both_tests_in_the_same_trials(tmp_path):
    small = {"objects": ["disk"], "n_configs": 3, "trials": 3, "t_max": 1.0, "workers": 1,
             "use_pipeline": False}
    hull = EscapeTask(**small).run(_context(tmp_path / "hull"))
    both = EscapeTask(**small, escape_tests=["hull", "separated"]).run(_context(tmp_path / "b"))
    assert hull["escape_tests"] == ["hull"] and both["escape_tests"] == ["hull", "separated"]
    row = both["objects"]["disk"]
    # the first test's results are the top-level ones, and the same as a hull-only run's
    assert row["per_config"] == row["by_test"]["hull"]["per_config"]
    assert row["per_config"]["mean"] == hull["objects"]["disk"]["per_config"]["mean"]
    a, b = (np.array(row["by_test"][t]["per_config"]["mean"]) for t in ("hull", "separated"))
    assert np.all(a <= b)  # separated fires at the hull escape or later
    with pytest.raises(ValueError, match="needs require_inside: true"):
        EscapeTask(**small, require_inside=False)
    with pytest.raises(ValueError, match="escape_tests must be"):
        EscapeTask(**small, escape_tests=["inside"])
