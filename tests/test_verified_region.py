"""Verified placement regions: the exact labeller certifies the predicted region's placements."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cagelearn.evaluation.verified_region import grid_neighbours, robust_best, verify_region
from cagelearn.planning.result import Robustness

SIZE = 10


def scene(blobs: list[tuple[int, int]]):
    """A 10 x 10 grid, row 0 in collision; true region: the 3 x 3 blocks centred at ``blobs``."""
    valid = np.ones((SIZE, SIZE), bool)
    valid[0] = False
    idx = np.flatnonzero(valid.reshape(-1))
    rows, cols = np.divmod(idx, SIZE)
    true = np.zeros(idx.size, bool)
    for r, c in blobs:
        true |= (np.abs(rows - r) <= 1) & (np.abs(cols - c) <= 1)
    q = np.where(true, 1.0 + 0.1 * rows + 0.01 * cols, 5.0)
    return idx, true, q


def oracle(true, q, calls):
    def label(pos):
        calls.append(len(pos))
        return true[pos], q[pos]
    return label


def test_neighbours_stay_on_the_grid_and_skip_collisions():
    idx, _, _ = scene([])
    near = grid_neighbours(idx, SIZE)
    corner = int(np.flatnonzero(idx == SIZE)[0])  # row 1, column 0: row 0 is in collision
    assert sorted(idx[near[corner]]) == [SIZE + 1, 2 * SIZE, 2 * SIZE + 1]
    middle = int(np.flatnonzero(idx == 5 * SIZE + 5)[0])
    assert len(near[middle]) == 8


def test_one_seed_inside_a_blob_certifies_all_of_it_and_closes_it():
    idx, true, q = scene([(5, 5)])
    probability = np.where(idx == 5 * SIZE + 5, 0.9, 0.1)  # the network found one cell
    calls = []
    v = verify_region(probability, probability > 0.5, idx, SIZE, oracle(true, q, calls), 100,
                      batch=8)
    assert np.array_equal(v.certified, true) and v.closed and not v.exhausted
    assert v.n_labels == 25  # the 3 x 3 blob and its ring of 16, nothing else
    assert max(calls) <= 8
    assert np.all(np.isnan(v.q_cl[~v.labelled]))


def test_a_blob_the_prediction_misses_stays_missed_and_false_alarms_cost_one_label():
    idx, true, q = scene([(3, 3), (7, 7)])
    predicted = np.isin(idx, [3 * SIZE + 3, 1 * SIZE + 8])  # one blob's centre, one false alarm
    v = verify_region(predicted.astype(float), predicted, idx, SIZE, oracle(true, q, []), 200)
    blob = np.isin(idx, [r * SIZE + c for r in (2, 3, 4) for c in (2, 3, 4)])
    assert np.array_equal(v.certified, blob)
    assert v.n_labels == 25 + 1 and v.closed


def test_the_budget_bounds_the_labels_and_an_open_region_says_so():
    idx, true, q = scene([(5, 5)])
    predicted = true.copy()
    v = verify_region(true.astype(float), predicted, idx, SIZE, oracle(true, q, []), 5, batch=3)
    assert v.n_labels == 5 and not v.closed and v.exhausted
    assert not np.any(v.certified & ~true)
    empty = verify_region(true.astype(float), predicted, idx, SIZE, oracle(true, q, []), 0)
    assert empty.n_labels == 0 and not empty.closed  # nothing certified is never closed
    assert robust_best(empty, lambda positions: []) is None


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.integers(1, 9), st.integers(0, 9)), max_size=3),
       st.integers(0, 2**32 - 1), st.integers(0, 120))
def test_no_false_positives_whatever_the_prediction(blobs, seed, budget):
    idx, true, q = scene(blobs)
    rng = np.random.default_rng(seed)
    probability = rng.random(idx.size)
    predicted = probability > 0.7
    v = verify_region(probability, predicted, idx, SIZE, oracle(true, q, []), budget)
    assert not np.any(v.certified & ~true)
    assert v.n_labels <= budget and np.array_equal(v.certified, v.labelled & true)


def figure(n_in_cage: int, worst: float | None) -> Robustness:
    return Robustness(n_poses=8, n_in_cage=n_in_cage, n_collision=0,
                      fraction_in_cage=n_in_cage / 8, worst_q_cl=worst, max_shift=1.0,
                      max_turn_deg=5.0)


def test_the_best_placement_is_the_most_robust_of_the_tightest():
    idx, true, q = scene([(5, 5)])
    v = verify_region(true.astype(float), true, idx, SIZE, oracle(true, q, []), 100)
    tightest = np.flatnonzero(v.certified)[np.argsort(q[v.certified], kind="stable")]
    asked = []

    def measure(positions):  # the tightest holds under 5 of 8 poses, the next two under all
        asked.append(list(positions))
        return [figure(5, 1.0), figure(8, 2.0), figure(8, 1.5), figure(3, 1.0)][:len(positions)]

    best = robust_best(v, measure, candidates=4)
    assert asked == [list(tightest[:4])]  # only the 4 tightest are measured
    assert best.position == tightest[2] and best.robustness.n_in_cage == 8
    assert best.robustness.worst_q_cl == 1.5 and best.tightest.n_in_cage == 5
    alone = robust_best(v, measure, candidates=1)
    assert alone.position == tightest[0]  # alone, the tightest is the best however weak
    with pytest.raises(ValueError, match="candidates must be an int >= 1, got 0"):
        robust_best(v, measure, candidates=0)


def test_bad_arguments_are_named():
    idx, true, q = scene([])
    with pytest.raises(ValueError, match="budget must be an int >= 0, got -1"):
        verify_region(np.zeros(idx.size), true, idx, SIZE, oracle(true, q, []), -1)
    with pytest.raises(ValueError, match="batch must be an int >= 1, got 0"):
        verify_region(np.zeros(idx.size), true, idx, SIZE, oracle(true, q, []), 4, batch=0)
    with pytest.raises(ValueError, match=r"one shape \(B,\)"):
        verify_region(np.zeros(3), true, idx, SIZE, oracle(true, q, []), 4)
    with pytest.raises(ValueError, match="size must be an int >= 1, got 0"):
        verify_region(np.zeros(idx.size), true, idx, 0, oracle(true, q, []), 4)
    with pytest.raises(ValueError, match=r"idx must lie in \[0, 16\) for a 4 x 4 grid"):
        verify_region(np.zeros(idx.size), true, idx, 4, oracle(true, q, []), 4)
    idx, true, q = scene([(5, 5)])
    some = verify_region(true.astype(float), true, idx, SIZE, oracle(true, q, []), 8)
    with pytest.raises(ValueError, match="robustness_of returned 0 figures for 4 placements"):
        robust_best(some, lambda positions: [])
