"""Tests for cagelearn.sampling: validity of every placement, distributions, API and errors."""

from __future__ import annotations

import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from cagelearn.geometry import WORKSPACE_HALF, clearance, signed_distance
from cagelearn.sampling import (
    MAX_TOOLS,
    Configurations,
    band_limits,
    in_band,
    sample_configurations,
)
from cagelearn.tools import ToolKind, default_tool_kinds, tool_disks_per_tool

KINDS = default_tool_kinds()


def blob_object(n_disks: int = 100, seed: int = 0) -> np.ndarray:
    """A connected-looking blob of ``n_disks`` disks about the origin (circumradius ~ 12)."""
    rng = np.random.default_rng(seed)
    angle = rng.uniform(0, 2 * np.pi, n_disks)
    rad = 8 * np.sqrt(rng.uniform(0, 1, n_disks))
    return np.column_stack(
        [rad * np.cos(angle), 0.7 * rad * np.sin(angle), rng.uniform(1.0, 4.0, n_disks)]
    )


def assert_valid(
    conf: Configurations,
    obj: np.ndarray,
    kinds,
    n_tools=(3, 4),
    band: tuple[float, float] | None = None,
) -> None:
    """Every rule of the sampler, checked on the float32-derived disks with geometry.clearance."""
    assert conf.kind_ids.dtype == np.int8 and conf.poses.dtype == np.float32
    counts = conf.n_tools
    assert set(np.unique(counts)) <= set(n_tools)
    slots = np.arange(MAX_TOOLS)[None, :]
    padding = slots >= counts[:, None]
    assert np.all(conf.kind_ids[padding] == -1) and np.all(conf.poses[padding] == 0)
    assert np.all((conf.kind_ids[~padding] >= 0) & (conf.kind_ids[~padding] < len(kinds)))
    theta = conf.poses[..., 2][~padding]
    assert np.all((theta >= 0) & (theta < np.pi))
    for i in range(len(conf)):
        per_tool = tool_disks_per_tool(kinds, conf.kind_ids[i], conf.poses[i].astype(np.float64))
        assert len(per_tool) == counts[i]
        np.testing.assert_array_equal(np.concatenate(per_tool), conf.tool_disks(i, kinds))
        for a, tool in enumerate(per_tool):
            assert clearance(obj, tool) > 0 and clearance(tool, obj) > 0
            assert np.all(np.abs(tool[:, :2]) + tool[:, 2:] <= WORKSPACE_HALF)
            for other in per_tool[a + 1 :]:
                assert clearance(tool, other) > 0
    if band is not None:
        refs = conf.poses[..., :2][~padding].astype(np.float64)
        assert np.all(in_band(refs, obj, *band))
        d = signed_distance(refs, obj)
        assert np.all((d >= band[0]) & (d < band[1]))


small_objects = (
    st.integers(1, 8)
    .flatmap(
        lambda k: st.lists(
            st.tuples(st.floats(-6, 6), st.floats(-6, 6), st.floats(0.5, 4)),
            min_size=k,
            max_size=k,
        )
    )
    .map(np.array)
)


@settings(max_examples=25, deadline=None)
@given(
    obj=small_objects,
    mode=st.sampled_from(["general", "band"]),
    n_tools=st.sets(st.integers(1, MAX_TOOLS), min_size=1).map(sorted),
    a_e=st.floats(0, 0.5),
    weights=st.none() | st.lists(st.floats(0.1, 5), min_size=3, max_size=3),
    seed=st.integers(0, 2**32 - 1),
)
def test_every_placement_is_valid(obj, mode, n_tools, a_e, weights, seed):
    conf = sample_configurations(
        obj,
        60,
        mode=mode,
        kinds=KINDS,
        rng=np.random.default_rng(seed),
        a_e=a_e,
        n_tools=n_tools,
        kind_weights=weights,
    )
    assert len(conf) == 60
    band = band_limits(a_e, 4.0) if mode == "band" else None
    assert_valid(conf, obj, KINDS, n_tools, band)


@pytest.mark.parametrize("mode", ["general", "band"])
def test_hundred_disk_object_is_valid(mode):
    obj = blob_object()
    conf = sample_configurations(
        obj, 1500, mode=mode, kinds=KINDS, rng=np.random.default_rng([7, 3]), a_e=0.05
    )
    assert_valid(conf, obj, KINDS, band=band_limits(0.05, 4.0) if mode == "band" else None)


def test_band_reference_points_are_uniform_over_an_annulus():
    # One object disk of radius R: the band is the annulus R + dis_min <= |x| < R + dis_max and a
    # one-disk tool never collides there, so |x| has CDF (s^2 - a^2) / (b^2 - a^2).
    radius, a_e = 6.0, 0.2
    dis_min, dis_max = band_limits(a_e, 4.0)
    a, b = radius + dis_min, radius + dis_max
    conf = sample_configurations(
        [[0.0, 0.0, radius]],
        4000,
        mode="band",
        kinds=KINDS[:1],
        n_tools=(1,),
        a_e=a_e,
        rng=np.random.default_rng(1),
    )
    xy = conf.poses[:, 0, :2].astype(np.float64)
    r = np.hypot(xy[:, 0], xy[:, 1])
    assert r.min() >= a and r.max() < b
    assert stats.kstest(r, lambda s: (s**2 - a**2) / (b**2 - a**2)).pvalue > 1e-3
    phi = np.arctan2(xy[:, 1], xy[:, 0])
    assert stats.kstest(phi, stats.uniform(-np.pi, 2 * np.pi).cdf).pvalue > 1e-3


def test_general_reference_points_cover_the_workspace():
    # A tiny object and one-disk tools: reference points uniform over [-30, 30]^2 (tool radius 2),
    # up to a hole of area ~20 around the object.
    conf = sample_configurations(
        [[0.0, 0.0, 0.5]],
        4000,
        mode="general",
        kinds=KINDS[:1],
        n_tools=(1,),
        rng=np.random.default_rng(2),
    )
    xy = conf.poses[:, 0, :2].astype(np.float64)
    for coord in xy.T:
        assert stats.kstest(coord, stats.uniform(-30, 60).cdf).pvalue > 1e-3
    theta = conf.poses[:, 0, 2].astype(np.float64)
    assert stats.kstest(theta, stats.uniform(0, np.pi).cdf).pvalue > 1e-3


def test_general_quadrants_are_balanced_with_default_tools():
    conf = sample_configurations(
        blob_object(), 2000, mode="general", kinds=KINDS, rng=np.random.default_rng(3)
    )
    refs = conf.poses[..., :2][conf.kind_ids >= 0]
    quadrant = 2 * (refs[:, 0] > 0) + (refs[:, 1] > 0)
    counts = np.bincount(quadrant, minlength=4)
    assert stats.chisquare(counts).pvalue > 1e-3
    assert np.abs(refs).max() > 29  # reaches the border region


def test_tool_counts_and_kinds_follow_their_distributions():
    n = 3000
    conf = sample_configurations(
        [[0.0, 0.0, 3.0]],
        n,
        mode="band",
        kinds=KINDS,
        kind_weights=(1, 0, 3),
        rng=np.random.default_rng(4),
    )
    three = np.count_nonzero(conf.n_tools == 3)
    assert abs(three - n / 2) < 4 * np.sqrt(n / 4)
    kinds = conf.kind_ids[conf.kind_ids >= 0]
    assert np.count_nonzero(kinds == 1) == 0
    m = kinds.size
    assert abs(np.count_nonzero(kinds == 2) - 0.75 * m) < 4 * np.sqrt(m * 0.75 * 0.25)


def test_band_uses_the_largest_tool_diameter():
    kinds = (ToolKind("thin", 1, 2.0), ToolKind("thick", 1, 4.0))
    obj = np.array([[0.0, 0.0, 5.0]])
    conf = sample_configurations(
        obj, 1000, mode="band", kinds=kinds, n_tools=(1,), rng=np.random.default_rng(5)
    )
    d = signed_distance(conf.poses[:, 0, :2].astype(np.float64), obj)
    assert d.min() >= 2.0 and d.max() > 12.0  # band [2, 14) of ct_d = 4, not [1, 7) of ct_d = 2


def test_same_rng_state_gives_identical_output():
    obj = blob_object(30)

    def run(seed):
        return sample_configurations(
            obj, 300, mode="band", kinds=KINDS, rng=np.random.default_rng([seed, 11]), a_e=0.1
        )

    a, b, c = run(0), run(0), run(1)
    np.testing.assert_array_equal(a.kind_ids, b.kind_ids)
    np.testing.assert_array_equal(a.poses, b.poses)
    assert not np.array_equal(a.poses, c.poses)


def test_subset_and_concat_round_trip():
    conf = sample_configurations(
        blob_object(20), 25, mode="general", kinds=KINDS, rng=np.random.default_rng(6)
    )
    parts = [
        conf.subset(slice(0, 7)),
        conf.subset(np.arange(7, 20)),
        conf.subset([20, 21, 22, 23, 24]),
    ]
    joined = Configurations.concat(parts)
    np.testing.assert_array_equal(joined.kind_ids, conf.kind_ids)
    np.testing.assert_array_equal(joined.poses, conf.poses)
    mask = conf.n_tools == 4
    assert len(conf.subset(mask)) == np.count_nonzero(mask)
    single = conf.subset(3)
    assert len(single) == 1
    np.testing.assert_array_equal(single.tool_disks(0, KINDS), conf.tool_disks(3, KINDS))
    assert len(Configurations.concat([])) == 0


def test_tool_disks_come_from_the_float32_poses():
    conf = sample_configurations(
        blob_object(20), 5, mode="band", kinds=KINDS, rng=np.random.default_rng(8)
    )
    for i in range(len(conf)):
        expected = [
            KINDS[k].disks(conf.poses[i, s].astype(np.float64))
            for s, k in enumerate(conf.kind_ids[i])
            if k >= 0
        ]
        np.testing.assert_array_equal(conf.tool_disks(i, KINDS), np.concatenate(expected))


def test_configurations_reject_wrong_arrays():
    with pytest.raises(ValueError, match="kind_ids"):
        Configurations(np.zeros((2, 3), np.int8), np.zeros((2, 3, 3), np.float32))
    with pytest.raises(ValueError, match="poses"):
        Configurations(np.zeros((2, 4), np.int8), np.zeros((2, 4, 3), np.float64))


def test_band_limits_known_values():
    assert band_limits(0.0, 4.0) == (2.0, 14.0)
    assert band_limits(0.5, 4.0) == (3.0, 15.0)
    assert band_limits(0.25, 2.0, gamma=2.0) == (1.25, 3.25)


def test_in_band_is_half_open():
    obj = [[0.0, 0.0, 5.0]]
    points = np.array([[7.0, 0.0], [0.0, -19.0], [6.5, 0.0], [13.0, 0.0], [0.0, 20.0]])
    np.testing.assert_array_equal(
        in_band(points, obj, 2.0, 14.0), [True, False, False, True, False]
    )
    assert in_band(points.reshape(5, 1, 2), obj, 2.0, 14.0).shape == (5, 1)


def test_cell_bounds_decide_like_the_exact_distance():
    from cagelearn.sampling import _BandSampler, _DistanceBounds

    obj = blob_object(40)
    field = _DistanceBounds(obj)
    dis_min, dis_max = band_limits(0.1, 4.0)
    rng = np.random.default_rng(9)
    xy = rng.uniform(-32, 32, (20000, 2))
    np.testing.assert_array_equal(
        _BandSampler(field, dis_min, dis_max).accept(xy), in_band(xy, obj, dis_min, dis_max)
    )
    radius = np.full(xy.shape[0], 2.0)
    exact = signed_distance(xy, obj) - 2.0 > 1e-9
    np.testing.assert_array_equal(field.clear_of(xy[:, 0], xy[:, 1], radius), exact)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"n": 0}, "n must be a positive integer"),
        ({"n": 2.5}, "n must be a positive integer"),
        ({"mode": "ring"}, "unknown mode 'ring'"),
        ({"n_tools": (0, 3)}, "n_tools values must lie in 1..4"),
        ({"n_tools": (5,)}, "n_tools values must lie in 1..4"),
        ({"n_tools": ()}, "n_tools must be a non-empty"),
        ({"n_tools": (3.5,)}, "n_tools must be a non-empty sequence of ints"),
        ({"a_e": 1.0}, "a_e must lie in"),
        ({"a_e": -0.1}, "a_e must lie in"),
        ({"kinds": ()}, "kinds is empty"),
        ({"kind_weights": (1, 2)}, "kind_weights"),
        ({"kind_weights": (0, 0, 0)}, "kind_weights"),
        ({"rng": 3}, "rng must be a numpy.random.Generator"),
        ({"max_rounds": 0}, "max_rounds"),
        ({"object_disks": np.zeros((2, 2))}, "object_disks"),
    ],
)
def test_bad_arguments_raise(kwargs, match):
    args = {
        "object_disks": [[0.0, 0.0, 3.0]],
        "n": 5,
        "mode": "band",
        "kinds": KINDS,
        "rng": np.random.default_rng(0),
    }
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        sample_configurations(args.pop("object_disks"), args.pop("n"), **args)


@pytest.mark.parametrize("mode", ["general", "band"])
def test_tools_too_big_to_fit_raise(mode):
    huge = (ToolKind("huge", 1, 70.0),)
    with pytest.raises(ValueError, match="after max_rounds=3"):
        sample_configurations(
            [[0.0, 0.0, 3.0]],
            5,
            mode=mode,
            kinds=huge,
            rng=np.random.default_rng(0),
            max_rounds=3,
        )


def test_band_outside_the_workspace_raises():
    with pytest.raises(ValueError, match="lies outside the workspace"):
        sample_configurations(
            [[0.0, 0.0, 50.0]], 5, mode="band", kinds=KINDS, rng=np.random.default_rng(0)
        )


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["general", "band"])
def test_speed_on_a_hundred_disk_object(mode):
    obj, n = blob_object(), 20000
    best = np.inf
    for rep in range(3):
        start = time.perf_counter()
        sample_configurations(
            obj, n, mode=mode, kinds=KINDS, rng=np.random.default_rng(rep), a_e=0.05
        )
        best = min(best, time.perf_counter() - start)
    assert n / best >= 20000
