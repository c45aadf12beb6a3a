"""Average precision at natural prevalence with a percentile bootstrap over objects, and the
paired difference of two networks scored on the same configurations.

Configurations of one object are correlated, so a resample draws *objects* with replacement
(:func:`cagelearn.acquisition.bootstrap.resample_indices`) and weights each configuration by
its object's count in the draw. AP is computed once per resample on the configurations sorted
by score once (:func:`weighted_average_precision`), so 2,000 resamples of ~400,000
configurations take seconds. Two networks are compared on the same resampled objects.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cagelearn.acquisition.bootstrap import (
    CONFIDENCE,
    DEFAULT_RESAMPLES,
    Interval,
    percentile_interval,
    resample_indices,
)


@dataclass(frozen=True)
class RankedLabels:
    """Labels ``(N,)`` in descending score order, ``last`` marking the last configuration of
    each run of equal scores (AP steps only between distinct scores), and ``group`` the
    object number (0..n_objects-1) of each."""

    labels: NDArray[np.float64]
    last: NDArray[np.bool_]
    group: NDArray[np.int64]
    n_objects: int

    @classmethod
    def of(cls, scores: ArrayLike, labels: ArrayLike, objects: ArrayLike) -> RankedLabels:
        """Rank ``(N,)`` scores (any monotone transform gives the same AP), 0/1 labels and
        object ids (any integers)."""
        s, y, o = (np.asarray(a) for a in (scores, labels, objects))
        if not (s.shape == y.shape == o.shape and s.ndim == 1 and s.size):
            raise ValueError(f"scores, labels and objects must be (N,) alike, got {s.shape}, "
                             f"{y.shape}, {o.shape}")
        if not np.isin(y, (0, 1)).all():
            raise ValueError("labels must be 0 or 1")
        order = np.argsort(-s.astype(np.float64), kind="stable")
        ranked = s[order]
        last = np.append(ranked[1:] != ranked[:-1], True)
        _, group = np.unique(o, return_inverse=True)
        return cls(y[order].astype(np.float64), last, group[order].astype(np.int64),
                   int(group.max()) + 1)


def weighted_average_precision(ranked: RankedLabels, weights: NDArray[np.float64]) -> float:
    """AP of ``ranked`` with configuration weights ``(N,)`` (in ranked order): the sum over
    distinct thresholds of the recall gained times the precision there, as
    ``torchmetrics``' binary AP for unit weights; NaN without a weighted positive."""
    tp = np.cumsum(weights * ranked.labels)[ranked.last]
    seen = np.cumsum(weights)[ranked.last]
    if tp[-1] <= 0:
        return float("nan")
    recall_gain = np.diff(tp, prepend=0.0) / tp[-1]
    return float(np.sum(recall_gain * tp / np.maximum(seen, 1e-300)))


def object_weights(ranked: RankedLabels, draw: NDArray[np.int64]) -> NDArray[np.float64]:
    """``(N,)`` weights of the ranked configurations under one draw of object numbers
    ``(n,)``: how often each configuration's object was drawn."""
    return np.bincount(draw, minlength=ranked.n_objects)[ranked.group].astype(np.float64)


@dataclass(frozen=True)
class APComparison:
    """Both networks' AP with their bootstrap intervals, and ``b − a`` paired."""

    a: Interval
    b: Interval
    difference: Interval

    def as_dict(self) -> dict[str, dict[str, float | int | None]]:
        return {"a": self.a.as_dict(), "b": self.b.as_dict(),
                "b_minus_a": self.difference.as_dict()}


def compare_ap(scores_a: ArrayLike, scores_b: ArrayLike, labels: ArrayLike, objects: ArrayLike,
               seed: int | Sequence[int] = 0, n_resamples: int = DEFAULT_RESAMPLES,
               confidence: float = CONFIDENCE) -> APComparison:
    """AP of two networks' scores ``(N,)`` on the same labelled configurations, each with its
    percentile interval over object resamples, and their paired difference ``b − a`` (the
    same resampled objects for both)."""
    ranked = [RankedLabels.of(s, labels, objects) for s in (scores_a, scores_b)]
    draws = resample_indices(ranked[0].n_objects, seed, n_resamples)
    values, samples = [], []
    for r in ranked:
        values.append(weighted_average_precision(r, np.ones(r.labels.size)))
        samples.append(np.array([weighted_average_precision(r, object_weights(r, draw))
                                 for draw in draws]))
    return APComparison(percentile_interval(values[0], samples[0], confidence),
                        percentile_interval(values[1], samples[1], confidence),
                        percentile_interval(values[1] - values[0], samples[1] - samples[0],
                                            confidence))
