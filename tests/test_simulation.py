"""The shaking simulation: sound physics (no tunnelling), escape tests, hold rates, bad input."""

import numpy as np
import pytest

from cagelearn.simulation import (
    ENGINES,
    ShakeParams,
    hold_rate,
    physics_substeps,
    shake_trial,
)
from cagelearn.simulation.contacts import _hull_distance, penetration, scene_checks
from cagelearn.simulation.hold import check_trials

RING = [np.array([[4.0 * np.cos(a), 4.0 * np.sin(a), 1.6]])
        for a in np.linspace(0, 2 * np.pi, 12, endpoint=False)]
"""Twelve disk tools on a circle of radius 4, neighbours overlapping by 1.1: a complete cage of
any disk of radius <= 2.4 inside it."""
DISK = np.array([[0.0, 0.0, 1.0]])
BAR = np.array([[x, 0.0, 0.5] for x in np.linspace(-1.5, 1.5, 7)])
"""A bar 4 long and 1 wide, free inside the ring (its inner radius is 2.4)."""
ONE_SIDE = [np.array([[4.0, 0.0, 2.0]]), np.array([[4.0, 3.0, 2.0]]),
            np.array([[5.0, 1.5, 2.0]])]
"""Three tools on one side of the disk: nothing holds it."""


def test_hull_distance_is_the_signed_distance_to_a_convex_polygon():
    square = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])
    assert _hull_distance(1.0, 1.0, square) == pytest.approx(-1.0)
    assert _hull_distance(3.0, 1.0, square) == pytest.approx(1.0)
    assert _hull_distance(3.0, 3.0, square) == pytest.approx(np.sqrt(2.0))
    segment = np.array([[-1.0, 0.0], [1.0, 0.0]])
    assert _hull_distance(0.0, 0.5, segment) == pytest.approx(0.5)


def test_scene_checks_move_the_object_and_find_overlaps_and_the_hull_gap():
    tools = np.array([[3.0, 0.0, 1.0]])
    # the tools and their hull given at (2, -1) and shifted by (1, 1): at (3, 0)
    depth, relative, gap = scene_checks(DISK, 1.5, 0.0, 0.3, tools - [1.0, 1.0, 0.0],
                                        np.array([[2.0, -1.0]]), 1.0, 1.0, 1.0)
    assert depth == pytest.approx(0.5) and relative == pytest.approx(0.5)
    assert gap == pytest.approx(-0.5)
    assert penetration(DISK, tools) == (0.0, 0.0)


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("obj", [DISK, BAR], ids=["disk", "bar"])
def test_a_complete_cage_never_lets_go(engine, obj):
    params = ShakeParams(step=2.0, t_max=2.0, engine=engine)
    for seed in range(3):
        rec = shake_trial(obj, RING, params, np.random.default_rng(seed))
        assert rec.escape_s == {"hull": 2.0, "literal": 2.0, "separated": 2.0}


def test_box2d_keeps_overlaps_within_the_tolerance_and_pymunk_is_flagged():
    params = ShakeParams(step=2.0, t_max=2.0)
    rec = shake_trial(BAR, RING, params, np.random.default_rng(0))
    assert rec.sound and 0 < rec.deepest_relative < 0.02
    # pymunk at its bound: bodies sink into each other, and the trial says so
    soft = shake_trial(BAR, RING, ShakeParams(step=2.0, t_max=2.0, engine="pymunk"),
                       np.random.default_rng(0))
    assert not soft.sound and soft.deepest_relative > params.overlap_tolerance


@pytest.mark.parametrize("engine", ENGINES)
def test_an_open_formation_lets_go_at_once_and_the_tests_fire_in_order(engine):
    params = ShakeParams(step=2.0, t_max=5.0, engine=engine)
    rec = shake_trial(DISK, ONE_SIDE, params, np.random.default_rng(0))
    assert rec.escape_s["hull"] < 0.02  # the centre starts outside the tools' hull
    assert rec.escape_s["literal"] <= rec.escape_s["separated"] < 1.0


def test_the_same_seed_gives_the_same_trajectory_and_hold_rate():
    params = ShakeParams(step=2.0, t_max=1.0, escape_test="separated")
    paths = [shake_trial(BAR, RING, params, np.random.default_rng(5), snapshots=True).path
             for _ in range(2)]
    np.testing.assert_array_equal(paths[0], paths[1])  # held to t_max: every physics step
    assert len(paths[0]) == 1 + 20 * physics_substeps(params, BAR, np.concatenate(RING))
    assert np.ptp(paths[0][:, 1]) > 0.1  # and it moved
    first, again = (hold_rate(BAR, RING[:9], params, trials=4, seed=3) for _ in range(2))
    assert first == again and first.trials == 4 and first.unsound_trials == 0


def test_hold_rate_tells_a_cage_from_an_open_formation():
    params = ShakeParams(step=2.0, t_max=1.0, escape_test="separated")
    assert hold_rate(DISK, RING, params, trials=3, seed=0).rate == 1.0
    assert hold_rate(DISK, ONE_SIDE, params, trials=3, seed=0).rate == 0.0


def test_substeps_follow_the_engines_bounds():
    tools = np.concatenate(RING)
    assert physics_substeps(ShakeParams(step=2.0), BAR, tools) == 8  # 2.83 / 0.375
    assert physics_substeps(ShakeParams(step=1.0), BAR, tools) == 4
    # pymunk: a quarter of the smallest radius (0.5) per physics step
    assert physics_substeps(ShakeParams(step=2.0, engine="pymunk"), BAR, tools) == 23


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"step": 2.0, "substeps": 5}, "Box2D's limit 0.375 units: use substeps >= 8"),
    ({"substeps": 0}, "substeps must be a positive int"),
    ({"engine": "ode"}, "engine must be one of"),
    ({"escape_test": "gone"}, "escape_test must be one of"),
    ({"overlap_tolerance": 0.0}, "overlap_tolerance must be a finite number > 0"),
])
def test_unstable_or_bad_parameters_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        ShakeParams(**kwargs)


def test_pymunk_substeps_below_its_bound_are_refused_with_the_bound_named():
    params = ShakeParams(step=2.0, substeps=5, engine="pymunk")
    with pytest.raises(ValueError, match=r"smallest disk radius 0\.5 = 0\.125 units"):
        shake_trial(BAR, RING, params, np.random.default_rng(0))


@pytest.mark.parametrize("trials", [0, -3, 2.5, "10", True])
def test_a_bad_trial_count_is_refused(trials):
    with pytest.raises(ValueError, match="number of shaking trials"):
        check_trials(trials)
