"""Disk-union geometry and caging tools: closed-form answers."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from cagelearn.geometry import (
    as_disks,
    bounding_radius,
    clearance,
    signed_distance,
    transform_disks,
)
from cagelearn.tools import ToolKind, default_tool_kinds, tool_disks_per_tool, tools_to_disks


def test_clearance_of_two_disks_is_gap_between_them() -> None:
    a = np.array([[0.0, 0.0, 1.0]])
    b = np.array([[5.0, 0.0, 2.0]])
    assert clearance(a, b) == pytest.approx(2.0)
    assert clearance(a, np.array([[2.5, 0.0, 2.0]])) == pytest.approx(-0.5)


@given(
    st.floats(-20, 20), st.floats(-20, 20), st.floats(-np.pi, np.pi),
    st.lists(st.tuples(st.floats(-10, 10), st.floats(-10, 10), st.floats(0.1, 3)),
             min_size=1, max_size=6),
)
def test_clearance_is_invariant_under_rigid_motion(x, y, theta, disks) -> None:
    a = np.array(disks)
    b = np.array([[15.0, 3.0, 1.0], [-12.0, 8.0, 2.0]])
    moved = clearance(transform_disks(a, x, y, theta), transform_disks(b, x, y, theta))
    assert moved == pytest.approx(clearance(a, b), abs=1e-9)


def test_signed_distance_and_bounding_radius() -> None:
    disks = np.array([[0.0, 0.0, 1.0], [3.0, 0.0, 1.0]])
    pts = np.array([[0.0, 5.0], [1.5, 0.0], [6.0, 0.0]])
    np.testing.assert_allclose(signed_distance(pts, disks), [4.0, 0.5, 2.0])
    assert bounding_radius(disks) == pytest.approx(4.0)


@pytest.mark.parametrize(
    ("bad", "needle"),
    [(np.zeros((3, 2)), "shape"), (np.array([[0, 0, -1.0]]), "radius"),
     (np.array([[np.nan, 0, 1.0]]), "non-finite"), (np.zeros((0, 3)), "empty")],
)
def test_as_disks_rejects_bad_input(bad, needle) -> None:
    with pytest.raises(ValueError, match=needle):
        as_disks(bad, "tool_disks")


def test_default_tool_kinds_have_the_documented_lengths() -> None:
    disk, short, long_ = default_tool_kinds(4.0)
    assert (disk.n_disks, short.n_disks, long_.n_disks) == (1, 3, 5)
    assert disk.length == pytest.approx(4.0)
    assert short.length == pytest.approx(8.0)
    assert long_.length == pytest.approx(12.0)


def test_tool_disks_follow_the_pose() -> None:
    bar = ToolKind("bar", 3, 2.0)
    disks = bar.disks((5.0, -1.0, np.pi / 2))
    np.testing.assert_allclose(disks[:, 0], 5.0, atol=1e-12)
    np.testing.assert_allclose(disks[:, 1], [-2.0, -1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(disks[:, 2], 1.0)
    # the farthest boundary point is half_extent from the reference point
    assert bounding_radius(disks, (5.0, -1.0)) == pytest.approx(bar.half_extent)


def test_tools_to_disks_skips_padding_and_concatenates() -> None:
    kinds = default_tool_kinds()
    ids = np.array([0, 2, -1, -1])
    poses = np.array([[1.0, 2.0, 0.0], [-5.0, 0.0, 0.3], [0, 0, 0], [0, 0, 0]])
    per_tool = tool_disks_per_tool(kinds, ids, poses)
    assert [len(t) for t in per_tool] == [1, 5]
    np.testing.assert_array_equal(tools_to_disks(kinds, ids, poses), np.concatenate(per_tool))
    with pytest.raises(ValueError, match="poses"):
        tools_to_disks(kinds, ids, poses[:2])


def test_tool_kind_validation() -> None:
    with pytest.raises(ValueError, match="n_disks"):
        ToolKind("x", 0)
    with pytest.raises(ValueError, match="diameter"):
        ToolKind("x", 1, -1.0)
