"""Tests for cagelearn.disks: exact disk-union area and the greedy inscribed-disk approximation."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely import affinity
from shapely.geometry import MultiPolygon, Point, Polygon, box

from cagelearn.disks import DiskApproximation, approximate_by_disks, union_area

A_E_GOAL = 0.06  # median a_e target at 100 disks (the paper's hook object: 0.051)


def buffered_union(disks: np.ndarray) -> shapely.Geometry:
    """The disk union as a fine polygon (1024 segments per circle, relative area error ~6e-6)."""
    return shapely.unary_union([Point(x, y).buffer(r, quad_segs=256) for x, y, r in disks])


def star(n_tips: int, inner: float, outer: float = 12.0) -> Polygon:
    t = np.arange(2 * n_tips) * np.pi / n_tips
    rad = np.where(np.arange(2 * n_tips) % 2 == 0, outer, inner)
    return Polygon(np.column_stack([rad * np.cos(t), rad * np.sin(t)]))


def l_shape() -> Polygon:
    return box(0, 0, 12, 4).union(box(0, 0, 4, 12))


def annulus(outer: float = 12.0, inner: float = 7.0) -> Polygon:
    ring = Point(0, 0).buffer(outer, quad_segs=64)
    return ring.difference(Point(0, 0).buffer(inner, quad_segs=64))


def hook() -> Polygon:
    arc = [(4 + 4 * np.cos(a), 6 + 4 * np.sin(a)) for a in np.linspace(np.pi, 0, 24)]
    return shapely.LineString([(0, -10), (0, 6), *arc]).buffer(1.5, cap_style="flat")


# ---------------------------------------------------------------- union_area


@given(
    x=st.floats(-20, 20),
    y=st.floats(-20, 20),
    r=st.floats(0.01, 15),
)
def test_union_area_single_disk_is_pi_r_squared(x: float, y: float, r: float) -> None:
    assert union_area([[x, y, r]]) == pytest.approx(np.pi * r * r, rel=1e-12)


def test_union_area_disjoint_nested_and_duplicate_disks() -> None:
    assert union_area([[0, 0, 1], [5, 0, 2]]) == pytest.approx(5 * np.pi, rel=1e-12)
    assert union_area([[0, 0, 3], [1, 0, 1], [0, 0, 3]]) == pytest.approx(9 * np.pi, rel=1e-12)
    assert union_area([[0, 0, 1], [2, 0, 1]]) == pytest.approx(2 * np.pi, rel=1e-12)  # tangent


@given(d=st.floats(0.01, 1.99))
def test_union_area_two_unit_disks_matches_lens_formula(d: float) -> None:
    lens = 2 * np.arccos(d / 2) - d / 2 * np.sqrt(4 - d * d)
    assert union_area([[0, 0, 1], [d, 0, 1]]) == pytest.approx(2 * np.pi - lens, rel=1e-10)


@settings(max_examples=30, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(-5, 5), st.floats(-5, 5), st.floats(0.2, 4)), min_size=1, max_size=12
    )
)
def test_union_area_matches_fine_polygon_union(rows: list[tuple[float, float, float]]) -> None:
    disks = np.array(rows)
    assert union_area(disks) == pytest.approx(buffered_union(disks).area, rel=2e-5)


def test_union_area_of_disks_equal_up_to_rounding_is_one_disk() -> None:
    assert union_area([[0, 0, 1], [0, 1e-139, 1]]) == pytest.approx(np.pi, rel=1e-12)
    assert union_area([[0, 0, 1], [0, 1e-139, 1], [0, 0, 0.5]]) == pytest.approx(np.pi, rel=1e-12)


def test_union_area_rejects_bad_disks() -> None:
    with pytest.raises(ValueError, match="radius"):
        union_area([[0, 0, 0]])
    with pytest.raises(ValueError, match="shape"):
        union_area([1, 2, 3])


# ---------------------------------------------------------------- approximate_by_disks


@settings(max_examples=15, deadline=None)
@given(x=st.floats(-15, 15), y=st.floats(-15, 15), r=st.floats(2, 14))
def test_disk_polygon_is_one_disk(x: float, y: float, r: float) -> None:
    approx = approximate_by_disks(Point(x, y).buffer(r, quad_segs=64))
    assert len(approx.disks) <= 2
    assert approx.a_e < 0.01
    assert np.hypot(approx.disks[0, 0] - x, approx.disks[0, 1] - y) < r / 100
    assert approx.disks[0, 2] == pytest.approx(r, rel=1e-3)


def test_square_with_one_disk_is_the_incircle() -> None:
    approx = approximate_by_disks(box(-5, -3, 5, 7), max_disks=1)
    np.testing.assert_allclose(approx.disks, [[0.0, 2.0, 5.0]], atol=1e-9)
    assert approx.a_e == pytest.approx(1 - np.pi / 4, abs=1e-9)


@pytest.mark.parametrize(
    "polygon",
    [box(-5, -5, 5, 5), box(-12, -2, 12, 2), annulus(), l_shape(), hook(), star(5, 5)],
    ids=["square", "rectangle", "annulus", "L", "hook", "star"],
)
def test_basic_shapes_meet_the_goal(polygon: Polygon) -> None:
    approx = approximate_by_disks(polygon)
    assert len(approx.disks) <= 100
    assert 0 <= approx.a_e < A_E_GOAL / 2  # well within the goal: measured a_e 0.002-0.02


def test_a_e_is_the_formula_of_the_returned_areas() -> None:
    polygon = l_shape()
    approx = approximate_by_disks(polygon)
    assert isinstance(approx, DiskApproximation)
    assert approx.area_original == polygon.area
    assert approx.area_approx == union_area(approx.disks)
    assert approx.a_e == (approx.area_original - approx.area_approx) / approx.area_original


@st.composite
def random_shapes(draw: st.DrawFn) -> Polygon:
    """Star-shaped polygons of smooth or spiky radius, sometimes with a hole, radius ~8-14."""
    n = 64
    t = np.arange(n) * 2 * np.pi / n
    coeffs = draw(st.lists(st.floats(-0.25, 0.25), min_size=6, max_size=6))
    spikes = draw(st.integers(0, 7))
    size = draw(st.floats(8, 14))
    rad = 1 + sum(c * np.cos((k + 1) * t + k) for k, c in enumerate(coeffs))
    if spikes:
        rad = rad * np.where(np.arange(n) % (n // (2 * spikes)) == 0, 1.4, 1.0)
    shell = np.column_stack([np.cos(t), np.sin(t)]) * (size * np.clip(rad, 0.3, None))[:, None]
    polygon = Polygon(shell)
    if draw(st.booleans()):
        polygon = polygon.difference(Point(0, 0).buffer(0.2 * size))
    return polygon


@settings(max_examples=20, deadline=None)
@given(polygon=random_shapes(), max_disks=st.sampled_from([10, 40, 100]))
def test_union_lies_in_shape_and_covers_it(polygon: Polygon, max_disks: int) -> None:
    approx = approximate_by_disks(polygon, max_disks)
    assert 1 <= len(approx.disks) <= max_disks
    assert np.all(approx.disks[:, 2] > 0)
    union = buffered_union(approx.disks)
    assert union.difference(polygon).area < 1e-3 * polygon.area
    assert approx.a_e >= -1e-9
    iou = union.intersection(polygon).area / union.union(polygon).area
    assert iou >= (0.9 if max_disks == 100 else 0.6)


def test_fewer_disks_give_the_greedy_prefix() -> None:
    polygon = hook()
    full = approximate_by_disks(polygon, 100)
    errors = []
    for n in (1, 10, 100):
        approx = approximate_by_disks(polygon, n)
        np.testing.assert_array_equal(approx.disks, full.disks[:n])
        errors.append(approx.a_e)
    assert errors[0] > errors[1] > errors[2]


def test_deterministic() -> None:
    a, b = approximate_by_disks(star(6, 6)), approximate_by_disks(star(6, 6))
    np.testing.assert_array_equal(a.disks, b.disks)
    assert a.a_e == b.a_e


@pytest.mark.parametrize("shift", [(3.0, -7.5), (-11.25, 0.5)])
def test_translation_moves_the_disks(shift: tuple[float, float]) -> None:
    polygon = l_shape()
    base = approximate_by_disks(polygon)
    moved = approximate_by_disks(affinity.translate(polygon, *shift))
    np.testing.assert_allclose(moved.disks, base.disks + np.array([*shift, 0.0]), atol=1e-9)
    assert moved.a_e == pytest.approx(base.a_e, abs=1e-12)


@pytest.mark.parametrize("degrees", [90.0, 33.0, 161.0])
@pytest.mark.parametrize("shape", [hook, l_shape], ids=["hook", "L"])
def test_rotation_keeps_the_error_and_rotates_the_largest_disk(shape, degrees: float) -> None:
    polygon = shape()
    centroid = polygon.centroid
    base = approximate_by_disks(polygon)
    turned = approximate_by_disks(affinity.rotate(polygon, degrees, origin=centroid))
    # the raster's orientation changes which sub-pixel gaps it sees: a_e 0.006-0.012 over angles
    assert turned.a_e == pytest.approx(base.a_e, abs=0.01)
    if shape is l_shape:  # a unique largest inscribed disk, at the inner corner
        c = np.array(centroid.coords[0])
        theta = np.radians(degrees)
        rot = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
        expected = (base.disks[0, :2] - c) @ rot.T + c
        assert np.hypot(*(turned.disks[0, :2] - expected)) < 0.1  # 2 pixels
        assert turned.disks[0, 2] == pytest.approx(base.disks[0, 2], abs=0.05)


def test_explicit_pixel_trades_speed_for_accuracy() -> None:
    polygon = star(5, 5)
    coarse = approximate_by_disks(polygon, pixel=0.5)
    fine = approximate_by_disks(polygon, pixel=0.05)
    assert 0 <= fine.a_e < coarse.a_e


@pytest.mark.parametrize("max_disks", [0, -3, 2.5, True, "10"])
def test_bad_max_disks(max_disks: object) -> None:
    with pytest.raises(ValueError, match="max_disks"):
        approximate_by_disks(box(0, 0, 1, 1), max_disks)  # type: ignore[arg-type]


@pytest.mark.parametrize("pixel", [0.0, -1.0, float("nan"), float("inf"), 1e-5])
def test_bad_pixel(pixel: float) -> None:
    with pytest.raises(ValueError, match="pixel"):
        approximate_by_disks(box(0, 0, 10, 10), pixel=pixel)


def test_pixel_too_coarse_for_the_shape() -> None:
    with pytest.raises(ValueError, match="too coarse"):
        approximate_by_disks(annulus(), pixel=30.0)


@pytest.mark.parametrize(
    ("polygon", "message"),
    [
        (Polygon(), "empty"),
        (Polygon([(0, 0), (1, 0), (2, 0)]), "invalid"),
        (Polygon([(0, 0), (3, 3), (3, 0), (0, 1)]), "invalid"),
        (MultiPolygon([box(0, 0, 1, 1), box(2, 2, 3, 3)]), "Polygon"),
    ],
    ids=["empty", "degenerate", "bowtie", "multipolygon"],
)
def test_bad_polygon(polygon: object, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        approximate_by_disks(polygon)  # type: ignore[arg-type]


@pytest.mark.slow
def test_median_error_on_the_shape_library_meets_the_goal() -> None:
    from cagelearn.shapes import generate_library

    errors = [approximate_by_disks(rec.polygon).a_e for rec in generate_library(200, 0)]
    assert np.all(np.array(errors) >= -1e-9)
    assert np.median(errors) <= A_E_GOAL
