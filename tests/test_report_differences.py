"""Paired and unpaired differences over seeds: known answers, the fallback, the excluded effect."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from cagelearn.report.differences import (
    PAIRED,
    UNPAIRED,
    Difference,
    difference,
    excluded,
    excluded_text,
    paired_difference,
    unpaired_difference,
)
from cagelearn.report.findings import DOES_NOT_HOLD, HOLDS, INCONCLUSIVE, Finding, compare
from cagelearn.report.seeds import SeedSummary, resolve, t_interval


def summary(values: dict[int, float]) -> SeedSummary:
    """A :class:`SeedSummary` of ``{seed: value}`` as :func:`~.seeds.summarize` makes one."""
    seeds = tuple(sorted(values))
    mean, sd, low, high = t_interval([values[s] for s in seeds])
    return SeedSummary(len(seeds), mean, sd, low, high, seeds, tuple(values[s] for s in seeds))


A = {0: 0.101, 1: 0.205, 2: 0.148, 3: 0.330, 4: 0.122}
B = {0: 0.121, 1: 0.231, 2: 0.160, 3: 0.362, 4: 0.139}  # a - b: -0.020 -0.026 -0.012 -0.032 -0.017


def test_paired_interval_is_scipys_paired_t_interval() -> None:
    a, b = summary(A), summary(B)
    d = paired_difference(a, b)
    test = stats.ttest_rel(list(A.values()), list(B.values()))
    ci = test.confidence_interval(0.95)
    assert d.kind == PAIRED and d.seeds == (0, 1, 2, 3, 4) and (d.n_a, d.n_b) == (5, 5)
    assert d.mean == pytest.approx(np.mean(list(A.values())) - np.mean(list(B.values())))
    assert (d.low, d.high) == pytest.approx((ci.low, ci.high))
    assert d.high < 0 and test.pvalue < 0.05 and d.direction == "a < b"
    # the seed spread hides it from the unpaired intervals
    assert resolve(a, b) == "unresolved" and unpaired_difference(a, b).direction == "unresolved"
    assert difference(a, b) == d


def test_paired_interval_of_a_hand_computed_sample() -> None:
    # differences 1, 2, 3: mean 2, sd 1, half-width t(0.975, 2) / sqrt(3) = 4.3027 / 1.7321
    d = paired_difference(summary({0: 11.0, 1: 12.0, 2: 13.0}), summary({0: 10.0, 1: 10.0,
                                                                           2: 10.0}))
    assert d.mean == pytest.approx(2.0)
    assert (d.low, d.high) == pytest.approx((2.0 - 2.4841, 2.0 + 2.4841), abs=1e-4)
    assert d.direction == "unresolved" and d.excluded == pytest.approx(4.4841, abs=1e-4)
    assert d.text() == "+2 [-0.484, +4.48] (n=3)"


def test_only_shared_seeds_are_paired() -> None:
    a = summary({0: 1.0, 1: 2.0, 2: 4.0, 7: 100.0})
    b = summary({0: 0.5, 1: 1.0, 2: 2.0, 9: -100.0})
    d = paired_difference(a, b)
    assert d.seeds == (0, 1, 2) and d.mean == pytest.approx((0.5 + 1.0 + 2.0) / 3)
    assert (d.low, d.high) == pytest.approx(t_interval([0.5, 1.0, 2.0])[2:])


def test_arms_without_two_shared_seeds_fall_back_to_the_unpaired_interval() -> None:
    a = summary({0: 0.10, 1: 0.11, 2: 0.12})
    b = summary({3: 0.30, 4: 0.31, 5: 0.32})
    assert paired_difference(a, b) is None
    d = difference(a, b)
    assert d.kind == UNPAIRED and d.seeds == () and (d.n_a, d.n_b) == (3, 3)
    assert (d.low, d.high) == pytest.approx((a.low - b.high, a.high - b.low))
    assert d.mean == pytest.approx(-0.2) and d.direction == resolve(a, b) == "a < b"
    assert d.text().endswith("(n=3/3)")
    one_shared = summary({0: 0.2, 8: 0.3, 9: 0.4})  # one seed in common: not a pair
    assert difference(a, one_shared).kind == UNPAIRED
    single = summary({0: 0.5})
    d = difference(a, single)
    assert d.kind == UNPAIRED and d.direction == "unresolved" and math.isinf(d.excluded)
    assert "no interval" in d.text()


def test_excluded_effect_is_the_larger_bound() -> None:
    assert excluded(-0.03, 0.01) == pytest.approx(0.03)
    assert excluded(-0.002, 0.05) == pytest.approx(0.05)
    assert math.isinf(excluded(math.nan, 1.0))
    assert excluded_text(-0.03, 0.01, ("singleres", 0.12)) == (
        "no difference larger than 0.03 (25% of singleres)")
    assert excluded_text(-0.03, 0.01) == "no difference larger than 0.03"
    assert excluded_text(math.nan, math.nan) == "no bound on the difference (one seed)"


def test_finding_takes_its_verdict_from_the_paired_interval() -> None:
    a, b = summary(A), summary(B)
    holds = compare("s", "a is lower", "ctx", "m", ("multires", a), ("singleres", b), "a < b")
    assert holds.verdict == HOLDS and holds.bound() == ""
    assert holds.paired == paired_difference(a, b) and holds.difference == holds.paired
    assert holds.unpaired.direction == "unresolved"
    assert compare("s", "c", "ctx", "m", ("x", a), ("y", b), "a > b").verdict == DOES_NOT_HOLD
    noisy = summary({0: 0.10, 1: 0.25, 2: 0.14, 3: 0.31, 4: 0.12})  # differences straddle 0
    open_ = compare("s", "c", "ctx", "m", ("x", noisy), ("y", b), "a < b")
    d = open_.paired
    assert open_.verdict == INCONCLUSIVE and d.low < 0 < d.high
    larger = max(abs(noisy.mean), abs(b.mean))
    assert open_.bound() == (f"no difference larger than {max(-d.low, d.high):.2g} "
                             f"({max(-d.low, d.high) / larger:.0%} of y)")
    # both differences go to the JSON and come back
    data = open_.to_dict()
    assert Difference.from_dict(data["paired"]) == d
    assert Difference.from_dict(data["unpaired"]) == open_.unpaired
    assert Finding.from_dict(data) == open_


def test_a_finding_without_shared_seeds_keeps_the_unpaired_verdict() -> None:
    a = summary({0: 0.10, 1: 0.11, 2: 0.12})
    b = summary({3: 0.30, 4: 0.31, 5: 0.32})
    f = compare("s", "c", "ctx", "m", ("x", a), ("y", b), "a < b")
    assert f.paired is None and f.verdict == HOLDS and f.to_dict()["paired"] is None
    assert f.difference == f.unpaired
