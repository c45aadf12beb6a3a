"""Alg. 1 on OMPL (cagelearn.caging.rrt): closed-form rings, cages, collisions, seeds, geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cagelearn.caging import label
from cagelearn.caging.rrt import (
    CertifiedSegment,
    EscapeQuery,
    PoseClearance,
    _shortest_arc,
    label_rrt,
    label_rrt_batch,
)
from cagelearn.geometry import clearance, transform_disks

TOL = 0.05
DISK = np.array([[0.0, 0.0, 1.5]])
ROD = np.array([[-3.0, 0.0, 1.5], [0.0, 0.0, 1.5], [3.0, 0.0, 1.5]])
# an L-shaped object whose reference point is off its disks
ELL = np.array(
    [[2.0, 1.0, 1.0], [3.5, 1.0, 1.0], [5.0, 1.0, 1.0], [5.0, 2.5, 1.0], [5.0, 4.0, 0.6]]
)


def ring(n: int, radius: float, rho: float = 2.0) -> np.ndarray:
    """``n`` tool disks of radius ``rho`` evenly on a circle of ``radius`` about the origin."""
    a = 2 * np.pi * np.arange(n) / n
    return np.column_stack([radius * np.cos(a), radius * np.sin(a), np.full(n, rho)])


def ring_gate(n: int, radius: float, rho: float, r: float) -> float:
    """Closed-form Q_cl of a centred disk (or radial rod) of radius ``r`` in ``ring(n, radius)``."""
    return radius * math.sin(math.pi / n) - rho - r


def query(obj: np.ndarray, tools: np.ndarray, max_iterations: int = 500) -> EscapeQuery:
    return EscapeQuery(
        obj,
        tools,
        max_iterations=max_iterations,
        range_factor=0.5,
        margin_factor=1.0,
        motion_step=1.0,
        resolution=TOL / 2,
        straight_exit=True,
    )


def test_disk_in_ring_matches_closed_form() -> None:
    tools = ring(8, 10.0)
    q_true = ring_gate(8, 10.0, 2.0, 1.5)
    lab = label_rrt(DISK, tools, tol=TOL, max_iterations=1000, seed=0)
    assert lab.method == "rrt" and lab.tolerance == TOL
    assert lab.eps_col == pytest.approx(10.0 - 3.5)
    # certified motions: an escape found at eps has clearance > eps - resolution/2 = eps - tol/4
    assert lab.q_cl <= q_true + TOL / 4
    assert lab.q_cl >= q_true - TOL - 0.02
    assert lab.in_cage and not lab.complete_cage and not lab.collision


def test_rod_must_turn_to_the_gate() -> None:
    tools = ring(8, 12.0)  # gates at 22.5 deg + k 45 deg: the rod (along x) must rotate
    q_true = ring_gate(8, 12.0, 2.0, 1.5)
    lab = label_rrt(ROD, tools, tol=TOL, max_iterations=3000, seed=0)
    assert q_true - TOL - 0.1 <= lab.q_cl <= q_true + TOL / 4
    assert lab.in_cage


def test_without_straight_exit_the_tree_runs_to_the_ball() -> None:
    tools = ring(8, 10.0)
    lab = label_rrt(DISK, tools, max_iterations=2000, range_factor=0.5, straight_exit=False, seed=0)
    q_true = ring_gate(8, 10.0, 2.0, 1.5)
    assert q_true - TOL - 0.02 <= lab.q_cl <= q_true + TOL / 4


def test_escape_distance_counts_free_radial_exits() -> None:
    q = query(DISK, ring(8, 10.0))
    q.segment.eps = 0.0
    radius = q.ball_radius  # 10 + 2 + 1.5
    assert q.escape_distance(np.array([radius + 0.1, 0.0, 0.0])) == 0.0
    # inside the ring, on a gate's bisector (22.5 deg): the radial exit passes the gate
    gate = np.array([math.cos(math.pi / 8), math.sin(math.pi / 8)])
    assert q.escape_distance(np.array([*(2.0 * gate), 0.0])) == 0.0
    # towards a tool disk (0 deg) it is blocked: distance to the ball remains
    assert q.escape_distance(np.array([2.0, 0.0, 0.0])) == pytest.approx(radius - 2.0)
    q.segment.eps = 0.5  # the gate (clearance 0.33) closes at this offset
    assert q.escape_distance(np.array([*(2.0 * gate), 0.0])) == pytest.approx(radius + 0.5 - 2.0)


def test_closed_ring_is_complete_cage() -> None:
    tools = ring(12, 12.0)  # neighbouring disks 6.2 apart, object needs 3 + 4 = 7
    assert ring_gate(12, 12.0, 2.0, 1.5) < 0
    lab = label_rrt(DISK, tools, tol=TOL, max_iterations=300, seed=0)
    assert lab.complete_cage and lab.q_cl == 0.0
    assert lab.in_cage and not lab.collision
    assert lab.eps_col == pytest.approx(12.0 - 3.5)


def test_tools_on_one_side_give_no_cage() -> None:
    tools = np.array([[10.0, y, 2.0] for y in (-4.0, -2.0, 0.0, 2.0, 4.0)])
    lab = label_rrt(ELL, tools, tol=TOL, max_iterations=1000, seed=0)
    eps_col = clearance(ELL, tools)
    assert lab.eps_col == pytest.approx(eps_col)
    assert eps_col - TOL <= lab.q_cl < eps_col
    assert not lab.in_cage and not lab.complete_cage


def test_collision_label() -> None:
    tools = np.array([[2.0, 0.0, 1.0]])
    lab = label_rrt(DISK, tools, seed=0)
    assert lab.collision and not lab.in_cage and lab.q_cl == 0.0
    assert lab.eps_col == pytest.approx(-0.5)
    assert lab.method == "rrt"


def test_same_seed_same_labels_and_trees() -> None:
    tools = [ring(8, 10.0), ring(6, 10.0)]
    first = label_rrt_batch(DISK, tools, max_iterations=400, seed=3)
    second = label_rrt_batch(DISK, tools, max_iterations=400, seed=3)
    assert first == second
    q = query(ROD, ring(8, 12.0), max_iterations=3000)
    runs = [q.can_escape(0.5, s) for s in (11, 11, 12, 13, 14)]
    assert runs[0] == runs[1]
    assert all(r.escaped for r in runs)
    assert len({r.iterations for r in runs[1:]}) > 1  # other seeds grow other trees


def test_dispatcher_runs_rrt() -> None:
    lab = label(DISK, ring(8, 10.0), method="rrt", max_iterations=300, seed=1)
    assert lab.method == "rrt"
    assert lab.q_cl <= ring_gate(8, 10.0, 2.0, 1.5) + TOL / 4


@pytest.mark.parametrize(
    ("option", "value"),
    [
        ("tol", 0.0),
        ("tol", float("nan")),
        ("max_iterations", 0),
        ("max_iterations", 2.5),
        ("seed", -1),
        ("range_factor", -1.0),
        ("margin_factor", 0.0),
        ("motion_step", 0.0),
        ("resolution", float("inf")),
    ],
)
def test_bad_options_raise(option: str, value: float) -> None:
    with pytest.raises(ValueError, match=option):
        label_rrt_batch(DISK, [ring(8, 10.0)], **{option: value})


@settings(max_examples=30, deadline=None)
@given(
    st.floats(-15, 15),
    st.floats(-15, 15),
    st.floats(-math.pi, math.pi),
    st.floats(0.0, 2.0),
    st.floats(0.05, 3.0),
)
def test_pose_clearance_matches_geometry(x, y, theta, eps, cap) -> None:
    tools = np.concatenate([ring(8, 10.0), [[14.0, -3.0, 0.7]]])
    geometry = PoseClearance(ELL, tools)
    poses = np.array([[x, y, theta], [x / 2, -y, theta + 1.0]])
    expected = np.array([clearance(transform_disks(ELL, *p), tools) for p in poses])
    np.testing.assert_allclose(geometry.exact(poses), expected, atol=1e-12)
    np.testing.assert_allclose(
        geometry.capped_margin(poses, eps, cap), np.minimum(expected - eps, cap), atol=1e-12
    )


def test_certified_segment_agrees_with_dense_sampling() -> None:
    tools = ring(8, 10.0)
    geometry = PoseClearance(ELL, tools)
    segment = CertifiedSegment(geometry, step=1.0, resolution=TOL / 2)
    rng = np.random.default_rng(0)
    s = np.linspace(0.0, 1.0, 4001)
    verdicts = []
    for _ in range(60):
        segment.eps = rng.uniform(0.0, 1.0)
        start = np.array([*rng.uniform(-3, 3, 2), rng.uniform(-np.pi, np.pi)])
        delta = np.array([*rng.normal(0, 3, 2), rng.normal(0, 0.5)])
        dense = geometry.exact(start + s[:, None] * delta) - segment.eps
        spacing = segment.displacement(delta) / (len(s) - 1)
        free = segment.is_free(start, delta)
        verdicts.append(free)
        if free:
            assert dense.min() > -segment.resolution / 2 - 1e-9
        else:
            assert dense.min() <= spacing / 2 + 1e-9
    assert 5 < sum(verdicts) < 55  # both verdicts exercised


def test_certificate_catches_thin_obstacle_between_poses() -> None:
    tools = np.array([[0.0, 5.0, 0.05]])  # a thin pin across a 10-unit move
    segment = CertifiedSegment(PoseClearance(DISK, tools), step=20.0, resolution=0.01)
    assert not segment.is_free(np.zeros(3), np.array([0.0, 10.0, 0.0]))
    assert segment.is_free(np.zeros(3), np.array([10.0, 0.0, 0.0]))


def test_rotation_takes_the_shortest_arc() -> None:
    # a rod far off centre swept from +170 to -170 degrees: 20 degrees the short way, clear
    # of a tool disk that blocks the long way round (at the rod's -90 degree position)
    rod = np.array([[8.0, 0.0, 0.5]])
    tools = np.array([[0.0, -8.0, 1.0]])
    q = query(rod, tools)
    start = np.array([0.0, 0.0, math.radians(170)])
    delta = _shortest_arc(start, np.array([0.0, 0.0, math.radians(-170)]))
    assert delta[2] == pytest.approx(math.radians(20))
    assert q.segment.is_free(start, delta)
    assert not q.segment.is_free(start, np.array([0.0, 0.0, math.radians(-340)]))


@pytest.mark.slow
@pytest.mark.parametrize(
    ("obj", "n", "radius", "r"),
    [
        (ROD, 8, 12.0, 1.5),
        (np.array([[x, 0.0, 1.0] for x in (-4.0, -2.0, 0.0, 2.0, 4.0)]), 10, 12.0, 1.0),
    ],
)
def test_rods_in_rings_at_the_default_cap(obj, n, radius, r) -> None:
    lab = label_rrt(obj, ring(n, radius), seed=0)
    q_true = ring_gate(n, radius, 2.0, r)
    assert q_true - TOL - 0.02 <= lab.q_cl <= q_true + TOL / 4
