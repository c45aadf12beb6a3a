"""Rendering: coverage vs closed forms and the brute-force definition, invariances, batching."""

import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cagelearn.geometry import signed_distance
from cagelearn.render import (
    padded_tool_disks,
    render_disks,
    render_disks_batch,
    render_object,
    render_scene,
    render_tools_batch,
)
from cagelearn.tools import default_tool_kinds, tools_to_disks

KINDS = default_tool_kinds()


def pixel_centres(size: int = 64, half: float = 32.0) -> tuple[np.ndarray, np.ndarray]:
    """x (columns) and y (rows) of the pixel centres, from docs/conventions.md."""
    p = 2 * half / size
    x = -half + (np.arange(size) + 0.5) * p
    y = half - (np.arange(size) + 0.5) * p
    return x, y


def brute_force(disks: np.ndarray, size: int = 64, half: float = 32.0) -> np.ndarray:
    """The definition: clip(0.5 - sd / pixel, 0, 1) at every pixel centre."""
    x, y = pixel_centres(size, half)
    points = np.stack(np.meshgrid(x, y), axis=-1)
    return np.clip(0.5 - signed_distance(points, disks) / (2 * half / size), 0, 1)


disk_unions = st.lists(
    st.tuples(st.floats(-40, 40), st.floats(-40, 40), st.floats(0.3, 12)),
    min_size=1,
    max_size=8,
).map(np.array)


@given(disk_unions)
@settings(max_examples=40, deadline=None)
def test_matches_definition(disks):
    np.testing.assert_allclose(render_disks(disks), brute_force(disks), atol=2e-6)


@pytest.mark.parametrize("r", [1.0, 2.0, 5.3, 11.0])
def test_total_coverage_is_disk_area(r):
    # the 1-px linear ramp integrates to pi r^2 + pi / 12 over the plane; pixel sampling adds an
    # error of perimeter scale that averages out over sub-pixel positions
    exact = np.pi * r**2 + np.pi / 12
    rng = np.random.default_rng(int(r * 10))
    totals = [
        render_disks([[x, y, r]]).sum(dtype=np.float64) for x, y in rng.uniform(-5, 5, (100, 2))
    ]
    assert np.max(np.abs(np.subtract(totals, exact))) < 0.01 * np.pi * r**2 + 0.5
    assert abs(np.mean(totals) - exact) < 0.05


@pytest.mark.parametrize("r", [2.0, 6.5])
def test_centroid_sub_pixel(r):
    xs, ys = pixel_centres()
    rng = np.random.default_rng(1)
    for cx, cy in rng.uniform(-20, 20, size=(10, 2)):
        image = render_disks([[cx, cy, r]]).astype(np.float64)
        mass = image.sum()
        assert abs((image.sum(axis=0) @ xs) / mass - cx) < 0.03
        assert abs((image.sum(axis=1) @ ys) / mass - cy) < 0.03


def test_inside_one_outside_zero():
    disks = np.array([[3.3, -7.1, 6.0], [-10.2, 4.4, 2.0]])
    xs, ys = pixel_centres()
    X, Y = np.meshgrid(xs, ys)
    sd = signed_distance(np.stack([X, Y], axis=-1), disks)
    image = render_disks(disks)
    assert np.all(image[sd <= -0.5] == 1.0)
    assert np.all(image[sd >= 0.5] == 0.0)
    assert np.all((image[np.abs(sd) < 0.49] > 0) & (image[np.abs(sd) < 0.49] < 1))


@given(disk_unions)
@settings(max_examples=40, deadline=None)
def test_rot90_equals_rotated_scene(disks):
    rotated = np.column_stack([-disks[:, 1], disks[:, 0], disks[:, 2]])  # +90 deg, exact
    np.testing.assert_array_equal(np.rot90(render_disks(disks)), render_disks(rotated))


def test_batch_equals_single():
    rng = np.random.default_rng(2)
    counts = np.array([0, 1, 5, 9, 3])
    disks = np.full((5, 9, 3), np.nan)  # padding is never read
    for b, n in enumerate(counts):
        disks[b, :n] = np.column_stack([rng.uniform(-30, 30, (n, 2)), rng.uniform(0.5, 6, n)])
    images = render_disks_batch(disks, counts)
    assert images.shape == (5, 64, 64) and images.dtype == np.float32
    np.testing.assert_array_equal(render_disks_batch(disks, counts, parallel=True), images)
    for b, n in enumerate(counts):
        np.testing.assert_array_equal(images[b], render_disks(disks[b, :n]))


def test_clipped_not_wrapped():
    image = render_disks([[31.0, 0.0, 3.0]])  # reaches 2 units past the right edge
    np.testing.assert_allclose(image, brute_force(np.array([[31.0, 0.0, 3.0]])), atol=2e-6)
    assert image[:, :50].max() == 0.0  # nothing wrapped onto the left side
    assert image[31, 63] == 1.0
    outside = render_disks([[40.0, 0.0, 2.0], [0.0, -50.0, 3.0]])
    assert outside.max() == 0.0


def test_empty_union_is_blank():
    assert render_disks(np.zeros((0, 3))).max() == 0.0


def test_scene_and_object_images():
    obj = np.array([[0.0, 0.0, 8.0], [6.0, 0.0, 4.0]])
    tools = np.array([[15.0, 0.0, 2.0], [-15.0, 3.0, 2.0]])
    scene = render_scene(obj, tools)
    assert scene.shape == (2, 64, 64) and scene.dtype == np.float32
    np.testing.assert_array_equal(scene[0], render_disks(obj))
    np.testing.assert_array_equal(scene[1], render_disks(tools))
    big = render_object(obj)
    assert big.shape == (256, 256)
    np.testing.assert_allclose(big, brute_force(obj, size=256), atol=2e-6)
    # 16 pixels per unit^2: both resolutions measure the same area
    assert abs(big.sum() / 16 - scene[0].sum()) < 0.01 * scene[0].sum()


def random_configurations(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    ids = rng.integers(0, len(KINDS), size=(n, 4)).astype(np.int8)
    ids[rng.random(n) < 0.5, 3] = -1
    xy = rng.uniform(-28, 28, size=(n, 4, 2))
    theta = rng.uniform(-np.pi, np.pi, size=(n, 4, 1))
    return ids, np.concatenate([xy, theta], axis=-1).astype(np.float32)


def test_tools_batch_matches_tool_disks():
    rng = np.random.default_rng(3)
    ids, poses = random_configurations(50, rng)
    disks, counts = padded_tool_disks(KINDS, ids, poses)
    images = render_tools_batch(KINDS, ids, poses)
    for b in range(50):
        expected = tools_to_disks(KINDS, ids[b], poses[b])
        assert counts[b] == expected.shape[0]
        np.testing.assert_allclose(disks[b, : counts[b]], expected, atol=1e-12)
        np.testing.assert_allclose(images[b], render_disks(expected), atol=1e-6)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: render_disks([[0.0, 0.0, -1.0]]), "radius"),
        (lambda: render_disks([[0.0, 0.0]]), "shape"),
        (lambda: render_disks([[0.0, 0.0, 1.0]], size=0), "size"),
        (lambda: render_disks([[0.0, 0.0, 1.0]], half=0.0), "half"),
        (lambda: render_disks_batch(np.ones((2, 3, 3)), [1, 4]), "counts"),
        (lambda: render_disks_batch(np.ones((2, 3, 3)), [1]), "counts"),
        (lambda: render_disks_batch(np.full((1, 2, 3), np.nan), [1]), "non-finite"),
        (lambda: padded_tool_disks(KINDS, [[3]], [[[0.0, 0.0, 0.0]]]), "kind id"),
    ],
)
def test_bad_input(call, message):
    with pytest.raises(ValueError, match=message):
        call()


@pytest.mark.slow
def test_tool_channel_rate():
    """Batched tool-channel rendering reaches 20,000 scenes/s (median of repeats)."""
    ids, poses = random_configurations(1024, np.random.default_rng(4))
    render_tools_batch(KINDS, ids, poses)
    rates = []
    for _ in range(20):
        start = time.perf_counter()
        render_tools_batch(KINDS, ids, poses)
        rates.append(1024 / (time.perf_counter() - start))
    assert np.median(rates) > 20_000
