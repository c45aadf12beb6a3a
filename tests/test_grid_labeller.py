"""Grid labeller: known answers, an independent dense-grid reference, invariances, monotonicity."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cagelearn.caging import label, label_batch
from cagelearn.caging.grid import GridObject, grid_resolution, label_grid_batch
from cagelearn.geometry import clearance, scale_disks, transform_disks
from cagelearn.tools import default_tool_kinds


def ring(n: int, radius: float, rho: float, phase: float = 0.0) -> np.ndarray:
    """``n`` disks of radius ``rho`` with centres on a circle of ``radius`` about the origin."""
    a = phase + np.arange(n) * 2 * np.pi / n
    return np.column_stack([radius * np.cos(a), radius * np.sin(a), np.full(n, rho)])


def segment_disks(p0, p1, r: float, pitch: float) -> np.ndarray:
    """Disks of radius ``r`` with centres from ``p0`` to ``p1``, at most ``pitch`` apart."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    n = max(2, math.ceil(np.linalg.norm(p1 - p0) / pitch) + 1)
    s = np.linspace(0.0, 1.0, n)[:, None]
    return np.column_stack([p0 + s * (p1 - p0), np.full(n, r)])


def bar_object(half_length: float = 4.0, a: float = 1.0) -> np.ndarray:
    """A stadium: disks of radius ``a`` along x in [-half_length, half_length], 0.25 apart."""
    return segment_disks((-half_length, 0), (half_length, 0), a, 0.25)


def bottle_trap(gate: float, wall: float = 8.0, rho: float = 1.0) -> np.ndarray:
    """A closed square of tool disks (centres at +-wall) with a gap in its top side.

    The top side's inner end disks sit at ``(+-gate, wall)``; walls are overlapping disks.
    """
    pitch = 0.5 * rho
    sides = [
        segment_disks((-wall, -wall), (wall, -wall), rho, pitch),
        segment_disks((-wall, -wall), (-wall, wall), rho, pitch),
        segment_disks((wall, -wall), (wall, wall), rho, pitch),
        segment_disks((-wall, wall), (-gate, wall), rho, pitch),
        segment_disks((gate, wall), (wall, wall), rho, pitch),
    ]
    return np.concatenate(sides)


def hook_object() -> np.ndarray:
    """A hook of radius-1.2 disks: a shank from (0, -8) to (0, 3) and a half-turn of radius 3."""
    a = np.linspace(np.pi, 0.0, 25)
    turn = np.column_stack([3 + 3 * np.cos(a), 3 + 3 * np.sin(a), np.full(25, 1.2)])
    return np.concatenate([segment_disks((0, -8), (0, 3), 1.2, 0.4), turn])


def tools_around(obj: np.ndarray, centre, rng: np.random.Generator) -> np.ndarray:
    """4-6 short or long bars, roughly tangent, 9-12 units from ``centre``, collision-free."""
    kinds = default_tool_kinds()
    while True:
        n = rng.integers(4, 7)
        phi = (np.arange(n) + rng.uniform(-0.3, 0.3, n)) * 2 * np.pi / n
        dist = rng.uniform(9, 12, n)
        tilt = rng.normal(0, 0.3, n)
        poses = np.column_stack(
            [centre[0] + dist * np.cos(phi), centre[1] + dist * np.sin(phi), phi + np.pi / 2 + tilt]
        )
        tools = np.concatenate([kinds[rng.integers(1, 3)].disks(p) for p in poses])
        if clearance(obj, tools) > 0.05:
            return tools


DISK = np.array([[0.0, 0.0, 1.0]])
BLOB = np.array([[0.0, 0.0, 1.0], [1.2, 0.3, 0.7], [-0.8, 0.9, 0.6], [0.2, -1.1, 0.8]])


def dense_reference(
    obj: np.ndarray, tools: np.ndarray, centre: np.ndarray, step: float, n_theta: int
) -> float:
    """Widest escaping path over the same grid, by Kruskal on a dense box (independent code).

    Grid: rotations about ``centre``, translations ``centre + (i, j) * step``. Node values are
    clearances capped at eps_col; nodes farther than ``T + rho_obj + eps_col`` from the tools'
    centre are the escape region.
    """
    o = centre
    local = obj[:, :2] - o
    rho_obj = np.max(np.hypot(*local.T) + obj[:, 2])
    eps_col = clearance(obj, tools)
    c_tools = tools[:, :2].mean(0)
    reach = np.max(np.hypot(*(tools[:, :2] - c_tools).T) + tools[:, 2])
    r_esc = reach + rho_obj + eps_col
    n = math.ceil((np.hypot(*(c_tools - o)) + r_esc) / step) + 3
    idx = np.arange(-n, n + 1)
    theta = np.arange(n_theta) * 2 * np.pi / n_theta
    ti, tj, tk = np.meshgrid(idx, idx, np.arange(n_theta), indexing="ij")
    rot = np.stack([np.cos(theta), np.sin(theta)], -1)  # (K, 2)
    px = rot[:, None, 0] * local[:, 0] - rot[:, None, 1] * local[:, 1]  # (K, N)
    py = rot[:, None, 1] * local[:, 0] + rot[:, None, 0] * local[:, 1]
    x = o[0] + ti[..., None] * step + px[tk]  # (n, n, K, N)
    y = o[1] + tj[..., None] * step + py[tk]
    d = np.hypot(x[..., None] - tools[:, 0], y[..., None] - tools[:, 1])
    value = np.min(d - obj[:, 2][:, None] - tools[:, 2], axis=(-2, -1))
    value = np.minimum(value, eps_col)
    escape = np.hypot(o[0] + ti * step - c_tools[0], o[1] + tj * step - c_tools[1]) >= r_esc
    shape = value.shape
    flat = value.ravel()
    parent = np.arange(flat.size)

    def find(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    start = np.ravel_multi_index((n, n, 0), shape)
    outside = int(np.flatnonzero(escape.ravel())[0])
    added = np.zeros(flat.size, dtype=bool)
    offsets = [(a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1)]
    for node in np.argsort(-flat, kind="stable"):
        if flat[node] <= 0:
            break
        added[node] = True
        i, j, k = np.unravel_index(node, shape)
        for a, b, c in offsets:
            if 0 <= i + a < shape[0] and 0 <= j + b < shape[1]:
                other = np.ravel_multi_index((i + a, j + b, (k + c) % n_theta), shape)
                if added[other]:
                    parent[find(other)] = find(node)
        if added[start] and added[outside] and find(start) == find(outside):
            return float(flat[node])
    return 0.0


@pytest.mark.parametrize("seed", [0, 1, 2, 9])  # 9 is a complete cage
def test_matches_dense_grid_reference(seed: int) -> None:
    """Partial cages of the blob in a jittered ring of 6 tools, at a coarse grid."""
    rng = np.random.default_rng(seed)
    obj = BLOB + np.append(rng.normal(0, 0.3, 2), 0.0)
    tools = ring(6, 4.3, 0.7, phase=rng.uniform(0, 7))
    tools += np.column_stack([rng.normal(0, 0.35, (6, 2)), rng.uniform(-0.3, 0.3, 6)])
    grid = GridObject(obj, cells_per_radius=3.0)
    got = grid.label(tools)
    assert got.q_cl < got.eps_col - 0.1  # the gate, not the start, sets the value
    assert got.complete_cage == (seed == 9)
    res = grid.resolution
    expected = dense_reference(obj, tools, grid.centre, res.step, res.n_theta)
    assert got.q_cl == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize(
    ("n", "radius", "rho", "r"), [(6, 4.0, 0.5, 1.0), (8, 6.0, 1.0, 1.0), (10, 7.0, 0.6, 1.2)]
)
def test_disk_in_ring_closed_form(n: int, radius: float, rho: float, r: float) -> None:
    shift = np.array([0.3, -0.2, 0.0])
    obj = DISK * [1, 1, r] + shift
    tools = ring(n, radius, rho, phase=0.37) + shift
    expected = radius * math.sin(math.pi / n) - rho - r
    got = label(obj, tools, step=0.1)
    assert got.eps_col == pytest.approx(radius - rho - r)
    assert abs(got.q_cl - expected) <= got.tolerance
    assert got.in_cage and not got.complete_cage and got.method == "grid"


def test_closed_ring_is_complete_cage() -> None:
    tools = ring(12, 6.0, 1.8)  # neighbours 3.1 apart, radii 1.8: overlapping
    got = label(DISK, tools, step=0.2)
    assert got.complete_cage and got.q_cl == 0.0 and got.in_cage and not got.collision


def test_tools_on_one_side_escape_at_start_node() -> None:
    bar = segment_disks((5.0, -3.0), (5.0, 3.0), 1.0, 0.5)  # vertical wall right of the blob
    grid = GridObject(BLOB)
    got = grid.label(bar)
    assert abs(got.q_cl - got.eps_col) <= 1e-9 and not got.in_cage
    assert got.eps_col == pytest.approx(clearance(BLOB, bar))


def test_aligned_wall_is_decided_at_the_start_node() -> None:
    obj = DISK
    wall = segment_disks((3.0, -4.0), (3.0, 4.0), 1.0, 0.5)  # a disk centre level with the object
    grid = GridObject(obj)
    result = grid.flood(wall, clearance(obj, wall))
    assert result.n_popped == 1 and result.q_cl == pytest.approx(1.0, abs=1e-12)


def test_collision() -> None:
    tools = np.array([[1.5, 0.0, 1.0], [-6.0, 0.0, 1.0]])
    got = label(DISK, tools)
    assert got.collision and not got.in_cage and got.q_cl == 0.0 and got.eps_col < 0


def test_bar_escapes_a_bottle_only_by_turning() -> None:
    """Gate between tool disks at (+-3, 8), radius 1: a vertical bar (radius 1) passes with
    clearance 3 - 1 - 1 = 1; the bar is 10 long, so horizontally it cannot pass at all.
    Every object disk must cross the gate segment, so no path does better (docs/labelling.md).
    """
    obj, tools = bar_object(), bottle_trap(gate=3.0)
    got = label(obj, tools, cells_per_radius=20)
    assert got.eps_col == pytest.approx(2.0)  # side walls at 8 - 1, bar ends at 5
    assert abs(got.q_cl - 1.0) <= got.tolerance
    assert got.in_cage and not got.complete_cage


def test_default_resolution_bar_in_bottle() -> None:
    obj, tools = bar_object(), bottle_trap(gate=3.0)
    got = label(obj, tools)
    assert got.tolerance == pytest.approx(grid_resolution(obj).tolerance)
    assert abs(got.q_cl - 1.0) <= got.tolerance and got.in_cage


def test_scaling_the_scene_scales_the_labels() -> None:
    tools = bottle_trap(gate=3.0)
    base = label(bar_object(), tools, cells_per_radius=12)
    for s in (0.5, 3.0):
        got = label(scale_disks(bar_object(), s), scale_disks(tools, s), cells_per_radius=12)
        assert got.eps_col == pytest.approx(s * base.eps_col, rel=1e-12)
        assert got.tolerance == pytest.approx(s * base.tolerance, rel=1e-9)
        assert got.q_cl == pytest.approx(s * base.q_cl, rel=1e-9)


@pytest.mark.parametrize("theta", [np.pi / 2, 0.7])
def test_rigid_motion_of_the_scene(theta: float) -> None:
    tools = bottle_trap(gate=3.0)
    base = label(bar_object(), tools, cells_per_radius=12)
    move = {"x": 5.0, "y": -7.5, "theta": theta}
    got = label(
        transform_disks(bar_object(), **move), transform_disks(tools, **move), cells_per_radius=12
    )
    assert got.eps_col == pytest.approx(base.eps_col, abs=1e-12)
    assert got.tolerance == pytest.approx(base.tolerance, rel=1e-9)
    if theta == np.pi / 2:  # the grid maps onto itself: same nodes, same answer
        assert got.q_cl == pytest.approx(base.q_cl, abs=1e-6)
    else:  # both are within one tolerance of the continuous value
        assert abs(got.q_cl - base.q_cl) <= 2 * base.tolerance


@settings(max_examples=25, deadline=None)
@given(
    x=st.floats(-8, 8),
    y=st.floats(-8, 8),
    rho=st.floats(0.3, 2.0),
)
def test_adding_a_tool_never_raises_q_cl(x: float, y: float, rho: float) -> None:
    tools = ring(8, 6.0, 1.0, phase=0.2)
    extra = np.vstack([tools, [x, y, rho]])
    before, after = label_grid_batch(BLOB, [tools, extra], cells_per_radius=3)
    assert after.q_cl <= before.q_cl + 1e-12
    assert after.eps_col <= before.eps_col


def test_tolerance_shrinks_and_q_cl_converges() -> None:
    obj, tools = bar_object(), bottle_trap(gate=3.0)
    labels = [label(obj, tools, cells_per_radius=c) for c in (4, 8, 16)]
    tols = [lab.tolerance for lab in labels]
    assert tols[0] > tols[1] > tols[2]
    for lab in labels:
        assert abs(lab.q_cl - 1.0) <= lab.tolerance


def test_resolution_defaults_and_bound() -> None:
    obj = bar_object()  # centre radius 4, circumradius 5
    res = grid_resolution(obj)
    assert res.step == pytest.approx(5 / 32)
    assert res.n_theta == math.ceil(2 * math.pi * 4 / res.step)
    d = math.sqrt(2) * res.step + 4 * 2 * math.pi / res.n_theta
    assert res.tolerance == pytest.approx(d / 2)
    assert grid_resolution(DISK).n_theta == 3  # rotating a single disk changes nothing


def test_batch_matches_single_labels() -> None:
    tool_sets = [ring(8, 6.0, 1.0), ring(6, 4.0, 0.5), segment_disks((4, -3), (4, 3), 1, 0.5)]
    batch = label_batch(BLOB, tool_sets, cells_per_radius=4)
    assert batch == [label(BLOB, t, cells_per_radius=4) for t in tool_sets]


@pytest.mark.parametrize(
    ("option", "value"),
    [
        ("cells_per_radius", 0.0),
        ("cells_per_radius", float("nan")),
        ("step", -1.0),
        ("n_theta", 2),
        ("n_theta", 3.5),
    ],
)
def test_bad_options_raise(option: str, value: float) -> None:
    with pytest.raises(ValueError, match=option):
        label(DISK, ring(8, 6.0, 1.0), **{option: value})


@pytest.mark.slow
def test_hook_among_random_tools_is_consistent_across_resolutions() -> None:
    """Dense reference at a coarse grid; coarse and default grids within their tolerances."""
    obj = hook_object()
    tiny, coarse, fine = (GridObject(obj, cells_per_radius=c) for c in (2, 8, 32))
    rng = np.random.default_rng(7)
    n_caged = 0
    for n in range(60):
        tools = tools_around(obj, fine.centre, rng)
        a, b = coarse.label(tools), fine.label(tools)
        assert abs(a.q_cl - b.q_cl) <= a.tolerance + b.tolerance
        n_caged += b.in_cage
        if n % 6 == 0:
            res = tiny.resolution
            expected = dense_reference(obj, tools, tiny.centre, res.step, res.n_theta)
            assert tiny.label(tools).q_cl == pytest.approx(expected, abs=1e-12)
    assert n_caged >= 5
