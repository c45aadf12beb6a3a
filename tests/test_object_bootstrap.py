"""AP with a bootstrap over objects: torchmetrics' AP for unit weights, weights as duplicated
rows, and paired differences with a known sign."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from torchmetrics.functional.classification import binary_average_precision

from cagelearn.models.object_bootstrap import (
    RankedLabels,
    compare_ap,
    object_weights,
    weighted_average_precision,
)


def scored(seed: int = 0, n: int = 5000, objects: int = 40):
    rng = np.random.default_rng(seed)
    y = (rng.random(n) < 0.05).astype(np.int64)
    s = np.round(rng.normal(size=n) + 2 * y, 1)  # rounded: many ties
    return s, y, rng.integers(0, objects, n), rng


def test_unit_weights_give_torchmetrics_ap_with_ties():
    s, y, o, _ = scored()
    ranked = RankedLabels.of(s, y, o)
    expected = float(binary_average_precision(torch.from_numpy(s), torch.from_numpy(y)))
    assert weighted_average_precision(ranked, np.ones(s.size)) == pytest.approx(expected,
                                                                                 abs=1e-6)


def test_an_object_drawn_twice_counts_as_its_rows_duplicated():
    s, y, o, _ = scored(1)
    ranked = RankedLabels.of(s, y, o)
    draw = np.array([0, 0, *range(1, 40)])  # object 0 twice, every other once
    twice = o == 0
    duplicated = RankedLabels.of(np.concatenate([s, s[twice]]), np.concatenate([y, y[twice]]),
                                 np.concatenate([o, o[twice]]))
    assert weighted_average_precision(ranked, object_weights(ranked, draw)) == pytest.approx(
        weighted_average_precision(duplicated, np.ones(duplicated.labels.size)), abs=1e-12)


def test_paired_difference_of_a_network_with_itself_is_zero_and_of_a_better_one_positive():
    s, y, o, rng = scored(2)
    same = compare_ap(s, s, y, o, seed=3, n_resamples=200)
    assert same.difference.value == 0 and same.difference.low == same.difference.high == 0
    better = compare_ap(s, s + y * rng.random(s.size), y, o, seed=3, n_resamples=200)
    assert better.difference.low > 0 and better.difference.resolved
    assert better.a.low <= better.a.value <= better.a.high
    assert better.a.as_dict() == same.a.as_dict()  # the same draws for the same seed


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="labels must be 0 or 1"):
        RankedLabels.of([0.1, 0.2], [0, 2], [0, 0])
    with pytest.raises(ValueError, match=r"\(N,\) alike"):
        RankedLabels.of([0.1, 0.2], [0, 1], [0])
