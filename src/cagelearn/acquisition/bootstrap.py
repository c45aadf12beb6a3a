"""Percentile bootstrap over query objects for Table 2 (intervals and paired differences).

Every mean or rate column of Table 2 is a ratio of per-query sums, ``Σ_i num_i / Σ_i den_i``
(:func:`cagelearn.acquisition.scoring.per_query`): a plain mean over queries has ``den_i = 1``,
a mean over the collision-free (or in-C_cage) cages has ``den_i`` = their count on query ``i``.
A bootstrap resample draws ``n`` of the ``n`` queries with replacement and recomputes the ratio;
the 95 % interval is the 2.5 and 97.5 percentiles of ``B`` resamples. A resample whose
denominator is 0 (e.g. none of its queries has a top-1 cage in C_cage) has no value: it is left
out and counted in :attr:`Interval.undefined`. Rows of the table are judged on the same queries,
so a difference between two rows is bootstrapped *paired*: both rows on the same resampled
queries (the same ``indices``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

DEFAULT_RESAMPLES = 2000
CONFIDENCE = 0.95
BOOTSTRAP_STREAM = 0x626F6F74
"""Second word of the bootstrap's seed ``[seed, BOOTSTRAP_STREAM]``, apart from the per-query
streams ``[seed, i]`` of the acquisition task."""


@dataclass(frozen=True)
class Interval:
    """A statistic and its percentile bootstrap interval (the statistic's units).

    Attributes:
        value: the statistic on the queries as they are (NaN where undefined).
        low, high: the interval's bounds (NaN where every resample is undefined).
        undefined: resamples left out because their statistic is undefined.
        n_resamples: resamples drawn.
    """

    value: float
    low: float
    high: float
    undefined: int
    n_resamples: int

    @property
    def resolved(self) -> bool:
        """True when the interval excludes 0 (for a difference: the sign is resolved)."""
        return (math.isfinite(self.low) and self.low > 0) or (
            math.isfinite(self.high) and self.high < 0)

    def as_dict(self) -> dict[str, float | int | None]:
        """JSON-ready ``value``, ``low``, ``high`` (None for NaN), ``undefined``."""
        def number(x: float) -> float | None:
            return float(x) if math.isfinite(x) else None

        return {"value": number(self.value), "low": number(self.low),
                "high": number(self.high), "undefined": self.undefined}

    def text(self, digits: int = 2, signed: bool = False) -> str:
        """``value [low, high]`` with ``digits`` decimals (``signed``: with a leading + or −;
        "—" where the value is undefined; the value alone where the interval is)."""
        def fmt(x: float) -> str:
            s = f"{x:+.{digits}f}" if signed else f"{x:.{digits}f}"
            return s.replace("-", "−")

        if not math.isfinite(self.value):
            return "—"
        if not (math.isfinite(self.low) and math.isfinite(self.high)):
            return fmt(self.value)
        return f"{fmt(self.value)} [{fmt(self.low)}, {fmt(self.high)}]"


def resample_indices(n_queries: int, seed: int | Sequence[int],
                     n_resamples: int = DEFAULT_RESAMPLES) -> NDArray[np.int64]:
    """``(n_resamples, n_queries)`` query indices drawn with replacement by
    ``numpy.random.default_rng(seed)``; the same for every row and column of one table."""
    if n_queries < 1 or n_resamples < 1:
        raise ValueError(f"need >= 1 query and >= 1 resample, got {n_queries}, {n_resamples}")
    rng = np.random.default_rng(seed)
    return rng.integers(0, n_queries, size=(n_resamples, n_queries))


def ratio(numerator: ArrayLike, denominator: ArrayLike | None = None) -> float:
    """``Σ numerator / Σ denominator`` over queries (``(n,)`` each; no denominator: the mean);
    NaN where the denominator sums to 0."""
    num = np.asarray(numerator, dtype=np.float64)
    den = np.ones_like(num) if denominator is None else np.asarray(denominator, np.float64)
    total = float(den.sum())
    return float(num.sum()) / total if total > 0 else math.nan


def _draws(numerator: ArrayLike, denominator: ArrayLike | None, indices: NDArray[np.int64]
           ) -> NDArray[np.float64]:
    """``(B,)`` the ratio on each resample (NaN where its denominator sums to 0)."""
    num = np.asarray(numerator, dtype=np.float64)
    den = np.ones_like(num) if denominator is None else np.asarray(denominator, np.float64)
    if num.shape != den.shape or num.ndim != 1:
        raise ValueError(f"numerator and denominator must be (n,) alike, got {num.shape}, "
                         f"{den.shape}")
    if indices.ndim != 2 or (indices.size and indices.max() >= num.shape[0]):
        raise ValueError(f"indices {indices.shape} do not index {num.shape[0]} queries")
    totals = den[indices].sum(axis=1)
    out = np.full(indices.shape[0], np.nan)
    np.divide(num[indices].sum(axis=1), totals, out=out, where=totals > 0)
    return out


def percentile_interval(value: float, draws: NDArray[np.float64], confidence: float = CONFIDENCE
                        ) -> Interval:
    """``value`` and the percentile interval at ``confidence`` of its resampled ``draws``
    ``(B,)`` (NaN draws are undefined resamples: left out and counted)."""
    if not 0 < confidence < 1:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")
    finite = draws[np.isfinite(draws)]
    low, high = (np.percentile(finite, [50 * (1 - confidence), 50 * (1 + confidence)])
                 if finite.size else (math.nan, math.nan))
    return Interval(value, float(low), float(high), int(draws.size - finite.size),
                    int(draws.size))


def bootstrap_ratio(numerator: ArrayLike, denominator: ArrayLike | None,
                    indices: NDArray[np.int64], confidence: float = CONFIDENCE) -> Interval:
    """``Σ num / Σ den`` over the ``(n,)`` per-query arrays and its percentile interval over
    the resamples ``indices`` ``(B, n)`` (:func:`resample_indices`); ``denominator`` None: a
    plain mean over queries."""
    return percentile_interval(ratio(numerator, denominator),
                               _draws(numerator, denominator, indices), confidence)


def paired_difference(a: tuple[ArrayLike, ArrayLike | None], b: tuple[ArrayLike, ArrayLike | None],
                      indices: NDArray[np.int64], confidence: float = CONFIDENCE) -> Interval:
    """Row ``a`` minus row ``b`` of one column, each a ``(numerator, denominator)`` pair of
    ``(n,)`` per-query arrays over the same queries, with its paired percentile interval (both
    ratios on the same resampled queries; undefined where either is)."""
    value = ratio(*a) - ratio(*b)
    return percentile_interval(value, _draws(*a, indices) - _draws(*b, indices), confidence)


PerQuery = dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]]
"""One row's columns as ``(numerator, denominator)`` per-query arrays (``scoring.per_query``)."""


@dataclass(frozen=True)
class Paired:
    """Row ``a`` minus row ``b`` in ``column``, paired over the same queries."""

    a: str
    b: str
    column: str
    difference: Interval

    def as_dict(self, digits: int = 2) -> dict[str, object]:
        """JSON-ready: ``a``, ``b``, ``column``, ``difference``, ``low``, ``high``,
        ``undefined``, ``resolved`` and ``text`` ("+0.12 [−0.05, +0.30], unresolved")."""
        d = self.difference.as_dict()
        return {"a": self.a, "b": self.b, "column": self.column, "difference": d.pop("value"),
                **d, "resolved": self.difference.resolved, "text": self.text(digits)}

    def text(self, digits: int = 2, mark: str = "") -> str:
        """``+0.12 [−0.05, +0.30], unresolved`` (or ``resolved``; ``mark`` after the
        interval)."""
        verdict = "resolved" if self.difference.resolved else "unresolved"
        return f"{self.difference.text(digits, signed=True)}{mark}, {verdict}"


def table_intervals(rows: dict[str, PerQuery], indices: NDArray[np.int64],
                    confidence: float = CONFIDENCE) -> dict[str, dict[str, Interval]]:
    """``[row][column]`` the interval of every column of every row, all on the same
    resamples ``indices`` ``(B, n_queries)``."""
    return {name: {key: bootstrap_ratio(num, den, indices, confidence)
                   for key, (num, den) in columns.items()} for name, columns in rows.items()}


def paired_table(rows: dict[str, PerQuery], columns: Sequence[str], indices: NDArray[np.int64],
                 confidence: float = CONFIDENCE) -> list[Paired]:
    """Every pair of rows ``a`` before ``b`` (in ``rows``' order) in each of ``columns``:
    ``a − b`` with its paired interval on the resamples ``indices``."""
    names = list(rows)
    return [Paired(a, b, key, paired_difference(rows[a][key], rows[b][key], indices, confidence))
            for i, a in enumerate(names) for b in names[i + 1:] for key in columns]
