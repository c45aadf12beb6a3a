"""Tests of cagelearn.shapes: library invariants, glyphs, named shapes and silhouette import."""

from __future__ import annotations

import dataclasses
import hashlib

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import MultiPolygon, Polygon, box

from cagelearn.shapes import (
    DEFAULT_CIRCUMRADIUS,
    FAMILY_ORDER,
    NAMED_SHAPES,
    SIZE_RANGE,
    ShapeRecord,
    circumradius,
    generate_library,
    iter_library,
    library_shape,
    named_shape,
    normalize_polygon,
    shape_from_image,
    shape_from_polygon,
)
from cagelearn.shapes.glyphs import glyph_polygon
from cagelearn.shapes.library import is_plausible
from cagelearn.shapes.procedural import FAMILIES, profile
from cagelearn.shapes.record import has_neck

N_DISTINCT = 5000


@pytest.fixture(scope="module")
def library() -> list[ShapeRecord]:
    return generate_library(N_DISTINCT, 0)


def iou(a: Polygon, b: Polygon) -> float:
    return a.intersection(b).area / a.union(b).area


def assert_normalised(polygon: Polygon, size: tuple[float, float] = SIZE_RANGE) -> None:
    assert isinstance(polygon, Polygon)
    assert polygon.is_valid and not polygon.is_empty
    assert np.allclose(polygon.centroid.coords[0], 0.0, atol=1e-6)
    assert size[0] - 1e-9 <= circumradius(polygon) <= size[1] + 1e-9
    assert polygon.exterior.is_ccw


# --- normalisation -------------------------------------------------------------------------------


def test_normalize_square_known_answer() -> None:
    square = box(4.0, 4.0, 6.0, 6.0)  # side 2 centred at (5, 5): circumradius sqrt(2)
    out = normalize_polygon(square, 10.0)
    assert_normalised(out, (10.0, 10.0))
    assert out.area == pytest.approx(200.0)  # side 10 sqrt(2)
    turned = normalize_polygon(square, 10.0, rotation=np.pi / 4)  # corners onto the axes
    xy = np.asarray(turned.exterior.coords)[:-1]
    assert np.allclose(np.sort(np.abs(xy).max(axis=1)), 10.0)
    assert np.allclose(np.sort(np.abs(xy).min(axis=1)), 0.0, atol=1e-9)


def test_normalize_refuses_bad_input() -> None:
    two = MultiPolygon([box(0, 0, 1, 1), box(3, 0, 4, 1)])
    with pytest.raises(ValueError, match="2 separate components"):
        normalize_polygon(two, 10.0)
    with pytest.raises(ValueError, match="not a valid polygon"):
        normalize_polygon(Polygon([(0, 0), (1, 1), (1, 0), (0, 1)]), 10.0)  # bow tie
    with pytest.raises(ValueError, match="empty"):
        normalize_polygon(Polygon(), 10.0)
    with pytest.raises(ValueError, match="circumradius"):
        normalize_polygon(box(0, 0, 1, 1), 0.0)


def test_shape_record_is_frozen() -> None:
    record = library_shape(0, 0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        record.id = "other"  # type: ignore[misc]


# --- library -------------------------------------------------------------------------------------


def test_same_seed_gives_identical_library() -> None:
    a, b = generate_library(48, 7), generate_library(48, 7)
    assert a == b
    assert all(x.polygon.equals_exact(y.polygon, 0.0) for x, y in zip(a, b, strict=True))
    other = generate_library(48, 8)
    assert all(x.polygon != y.polygon for x, y in zip(a, other, strict=True))


def test_prefix_stability(library: list[ShapeRecord]) -> None:
    short = generate_library(10, 0)
    assert library[:10] == short
    assert [r.id for r in short] == [f"{FAMILY_ORDER[i]}-{i:05d}" for i in range(10)]
    assert list(iter_library(10, 0)) == short


def test_every_family_in_first_100(library: list[ShapeRecord]) -> None:
    assert len(FAMILIES) >= 8
    assert {r.family for r in library[:100]} == set(FAMILY_ORDER)


def test_library_polygons_are_normalised(library: list[ShapeRecord]) -> None:
    sample = library[: 20 * len(FAMILY_ORDER)]
    for record in sample:
        assert_normalised(record.polygon)
        assert is_plausible(record.polygon)
        assert not has_neck(record.polygon, 0.75), record.id
        assert record.id.startswith(f"{record.family}-")
    sizes = np.array([r.circumradius for r in sample])
    assert sizes.min() < 9.0 and sizes.max() > 13.0  # spread over SIZE_RANGE


def test_library_objects_are_distinct(library: list[ShapeRecord]) -> None:
    assert len({r.id for r in library}) == N_DISTINCT
    digests = {
        hashlib.sha1(np.round(np.asarray(r.polygon.exterior.coords), 4).tobytes()).hexdigest()
        for r in library
    }
    assert len(digests) == N_DISTINCT


def test_library_sources_say_how_made(library: list[ShapeRecord]) -> None:
    for record in library[: len(FAMILY_ORDER)]:
        if record.family == "glyph":
            assert record.source.startswith("font:") and ":glyph '" in record.source
        else:
            assert record.source.startswith(f"procedural:{record.family}(")


def test_library_has_concave_and_holed_shapes(library: list[ShapeRecord]) -> None:
    sample = library[:320]
    solidity = np.array([r.polygon.area / r.polygon.convex_hull.area for r in sample])
    assert np.mean(solidity < 0.8) > 0.3  # many objects have concavities to exploit
    assert any(r.polygon.interiors for r in sample if r.family == "washer")
    assert any(r.polygon.interiors for r in sample if r.family == "glyph")


def test_bad_counts_and_seeds_raise() -> None:
    for bad in (-1, 1.5, True):
        with pytest.raises(ValueError, match="seed"):
            generate_library(3, bad)  # type: ignore[arg-type]
        with pytest.raises(ValueError, match="n must"):
            iter_library(bad, 0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="letter"):
        profile("Q", 1.0, 0.2, 0.2)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), index=st.integers(0, 10**6))
def test_generation_always_valid_single_piece(seed: int, index: int) -> None:
    record = library_shape(seed, index)
    assert record.family == FAMILY_ORDER[index % len(FAMILY_ORDER)]
    assert_normalised(record.polygon)
    assert record == library_shape(seed, index)


# --- glyphs --------------------------------------------------------------------------------------


def test_glyph_holes_and_disconnected_glyphs() -> None:
    assert len(glyph_polygon("DejaVuSans.ttf", "G").interiors) == 0
    assert len(glyph_polygon("DejaVuSans.ttf", "O").interiors) == 1
    assert len(glyph_polygon("DejaVuSans-Bold.ttf", "B").interiors) == 2
    assert len(glyph_polygon("DejaVuSerif.ttf", "e").interiors) == 1
    for char in "ij%":
        with pytest.raises(ValueError, match="separate components"):
            glyph_polygon("DejaVuSans.ttf", char)
    with pytest.raises(ValueError, match="font_file"):
        glyph_polygon("NoSuchFont.ttf", "A")


# --- named shapes --------------------------------------------------------------------------------


def test_named_shapes() -> None:
    for name in (
        "hook",
        "disk",
        "clench",
        "cone",
        "balloon_animal",
        "washer",
        "pin",
        "hourglass",
        "duck",
        "drill",
    ):
        record = named_shape(name)
        assert record.family == "named" and record.source == f"named:{name}"
        assert_normalised(record.polygon)
    disk = named_shape("disk", seed=3).polygon
    assert disk.area == pytest.approx(np.pi * circumradius(disk) ** 2, rel=1e-3)
    assert len(named_shape("washer").polygon.interiors) == 1
    hook = named_shape("hook").polygon
    assert hook.area / hook.convex_hull.area < 0.6
    big, small = named_shape("duck", seed=1).polygon, named_shape("duck", seed=2).polygon
    ratio = circumradius(big) / circumradius(small)
    assert big.area == pytest.approx(small.area * ratio**2)


def test_unknown_name_lists_known_names() -> None:
    with pytest.raises(ValueError, match=r"known names: .*hook.*drill"):
        named_shape("teapot")
    assert set(NAMED_SHAPES) >= {"hook", "duck", "drill"}


# --- import from images and polygons -------------------------------------------------------------

L_SHAPE = np.array([(40, 30), (90, 30), (90, 120), (170, 120), (170, 170), (40, 170)], np.int32)
"""An asymmetric L in pixel (col, row) coordinates: a mirrored import would not match it."""


def drawn(points: np.ndarray, dark_object: bool, size: int = 200) -> np.ndarray:
    image = np.full((size, size), 255 if dark_object else 0, np.uint8)
    cv2.fillPoly(image, [points], 0 if dark_object else 255)
    return image


def expected_l(circumradius: float = DEFAULT_CIRCUMRADIUS) -> Polygon:
    return normalize_polygon(Polygon(L_SHAPE * np.array([1, -1])), circumradius)


@pytest.mark.parametrize("dark_object", [True, False])
def test_image_round_trip_both_polarities(dark_object: bool) -> None:
    record = shape_from_image(drawn(L_SHAPE, dark_object))
    assert record.family == "image" and record.source == "image:<array 200x200>"
    assert_normalised(record.polygon, (DEFAULT_CIRCUMRADIUS, DEFAULT_CIRCUMRADIUS))
    want = expected_l()
    assert record.polygon.area == pytest.approx(want.area, rel=0.05)
    assert iou(record.polygon, want) > 0.95


@pytest.mark.parametrize("suffix", [".png", ".jpg"])
def test_image_file_round_trip(tmp_path, suffix: str) -> None:
    image = np.full((200, 200, 3), 250, np.uint8)
    cv2.circle(image, (100, 95), 70, (30, 60, 90), -1)
    path = tmp_path / f"disk{suffix}"
    cv2.imwrite(str(path), image)
    record = shape_from_image(path, circumradius=9.0)
    assert record.source == f"image:disk{suffix}"
    disk = Polygon(np.column_stack([np.cos(t := np.linspace(0, 2 * np.pi, 256)), np.sin(t)]) * 9)
    assert_normalised(record.polygon, (9.0, 9.0))
    assert iou(record.polygon, disk) > 0.95


def test_ring_keeps_its_hole() -> None:
    image = np.full((200, 200), 255, np.uint8)
    cv2.circle(image, (100, 100), 80, 0, -1)
    cv2.circle(image, (100, 100), 40, 255, -1)
    polygon = shape_from_image(image).polygon
    assert len(polygon.interiors) == 1
    hole = Polygon(polygon.interiors[0])
    assert hole.area / Polygon(polygon.exterior).area == pytest.approx(0.25, rel=0.06)


def test_two_blobs_raise() -> None:
    image = np.full((200, 200), 255, np.uint8)
    cv2.circle(image, (50, 100), 30, 0, -1)
    cv2.circle(image, (150, 100), 25, 0, -1)
    with pytest.raises(ValueError, match="2 separate pieces"):
        shape_from_image(image)


def test_specks_are_dropped() -> None:
    image = drawn(L_SHAPE, dark_object=True)
    for x, y in [(10, 10), (185, 20), (150, 60)]:
        cv2.circle(image, (x, y), 2, 0, -1)  # specks on the background
    image[150, 60:62] = 255  # a speck hole inside the object
    polygon = shape_from_image(image).polygon
    assert len(polygon.interiors) == 0
    assert iou(polygon, expected_l()) > 0.95
    with pytest.raises(ValueError, match="4 separate pieces"):
        shape_from_image(image, min_speck_fraction=0.0)


def test_empty_and_unreadable_images_raise(tmp_path) -> None:
    for value in (0, 255):
        with pytest.raises(ValueError, match="empty silhouette"):
            shape_from_image(np.full((50, 50), value, np.uint8))
    missing = tmp_path / "missing.png"
    with pytest.raises(ValueError, match=r"missing\.png"):
        shape_from_image(missing)
    garbage = tmp_path / "garbage.png"
    garbage.write_text("not an image")
    with pytest.raises(ValueError, match=r"garbage\.png"):
        shape_from_image(str(garbage))
    with pytest.raises(ValueError, match="min_speck_fraction"):
        shape_from_image(drawn(L_SHAPE, True), min_speck_fraction=1.5)


def test_float_colour_array_is_accepted() -> None:
    image = drawn(L_SHAPE, dark_object=False).astype(np.float64) / 255
    record = shape_from_image(np.dstack([image] * 3))
    assert iou(record.polygon, expected_l()) > 0.95


def test_shape_from_polygon() -> None:
    outer = [(0, 0), (4, 0), (4, 4), (0, 4)]
    hole = [(1, 1), (3, 1), (3, 3), (1, 3)]
    record = shape_from_polygon(outer, [hole], family="frame", source="test")
    assert (record.family, record.source) == ("frame", "test")
    assert record.id.startswith("frame-")
    assert_normalised(record.polygon, (DEFAULT_CIRCUMRADIUS, DEFAULT_CIRCUMRADIUS))
    assert len(record.polygon.interiors) == 1
    side = DEFAULT_CIRCUMRADIUS * np.sqrt(2)  # outer square's corners on the circumcircle
    assert record.polygon.area == pytest.approx(side**2 * 0.75)
    with pytest.raises(ValueError, match="not a valid polygon"):
        shape_from_polygon([(0, 0), (1, 1), (1, 0), (0, 1)])
