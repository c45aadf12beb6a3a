"""The difference ``a - b`` of two arms of a comparison over seeds: paired where they share seeds.

The same seed gives two arms of a sweep the same random initialisation stream and training
shuffle and, on one dataset, the same object subset and set compositions, so what the seed adds
to both largely cancels in the per-seed difference (the interval stays valid where it shares
less: the seeds are independent draws). :func:`paired_difference` takes the 95 % Student-t
interval of those differences over the seeds the arms share (at least two; ``t`` with
``n - 1`` degrees of freedom, as :func:`scipy.stats.ttest_rel`). Arms without two shared seeds
fall back to :func:`unpaired_difference`: the values of ``a - b`` that the two arms' own t
intervals allow, which exclude 0 exactly where those intervals separate (the rule of
:func:`~cagelearn.report.seeds.resolve`). :func:`difference` picks the one a verdict rests on.

An interval that holds 0 still bounds the effect: it excludes every difference larger than
:attr:`Difference.excluded` in either direction ("no difference larger than X").
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

from cagelearn.report.seeds import SeedSummary, direction, t_interval, unpaired_bounds

PAIRED = "paired"
UNPAIRED = "unpaired"


@dataclass(frozen=True)
class Difference:
    """``a - b`` over seeds, in the metric's units.

    Attributes:
        kind: :data:`PAIRED` (t interval of the per-seed differences) or :data:`UNPAIRED`
            (bounds from the two arms' own intervals).
        mean: the mean per-seed difference (paired) or ``a.mean - b.mean`` (unpaired).
        low, high: the 95 % interval (NaN where an arm has one seed).
        seeds: the shared seeds a paired difference is taken over (empty when unpaired).
        n_a, n_b: the seeds behind each arm (both ``len(seeds)`` when paired).
    """

    kind: str
    mean: float
    low: float
    high: float
    seeds: tuple[int, ...]
    n_a: int
    n_b: int

    @property
    def direction(self) -> str:
        """``"a < b"``, ``"a > b"`` or ``"unresolved"`` (the interval holds 0)."""
        return direction(self.low, self.high)

    @property
    def excluded(self) -> float:
        """The smallest size of difference the interval excludes (:func:`excluded`)."""
        return excluded(self.low, self.high)

    def text(self, digits: int = 3) -> str:
        """``+0.012 [-0.004, +0.028] (n=3)`` (paired: ``n`` shared seeds) or ``(n=3/3)``
        (unpaired: the seeds of each arm)."""
        n = f"n={len(self.seeds)}" if self.kind == PAIRED else f"n={self.n_a}/{self.n_b}"
        if not math.isfinite(self.low):
            return f"{self.mean:+.{digits}g} ({n}, no interval)"
        return (f"{self.mean:+.{digits}g} [{self.low:+.{digits}g}, {self.high:+.{digits}g}] "
                f"({n})")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready data (NaN bounds as None)."""
        return {k: None if isinstance(v, float) and math.isnan(v) else v
                for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Difference:
        """The inverse of :meth:`to_dict`."""
        bounds = {k: math.nan if data[k] is None else float(data[k])
                  for k in ("mean", "low", "high")}
        return cls(str(data["kind"]), **bounds, seeds=tuple(int(s) for s in data["seeds"]),
                   n_a=int(data["n_a"]), n_b=int(data["n_b"]))


def paired_difference(a: SeedSummary, b: SeedSummary) -> Difference | None:
    """The t interval of ``a - b`` per shared seed; None with fewer than two shared seeds."""
    a_by_seed = dict(zip(a.seeds, a.values, strict=True))
    b_by_seed = dict(zip(b.seeds, b.values, strict=True))
    shared = tuple(sorted(a_by_seed.keys() & b_by_seed.keys()))
    if len(shared) < 2:
        return None
    mean, _, low, high = t_interval([a_by_seed[s] - b_by_seed[s] for s in shared])
    return Difference(PAIRED, mean, low, high, shared, len(shared), len(shared))


def unpaired_difference(a: SeedSummary, b: SeedSummary) -> Difference:
    """``a.mean - b.mean`` with the bounds of :func:`~cagelearn.report.seeds.unpaired_bounds`."""
    low, high = unpaired_bounds(a, b)
    return Difference(UNPAIRED, a.mean - b.mean, low, high, (), a.n, b.n)


def difference(a: SeedSummary, b: SeedSummary) -> Difference:
    """The difference a verdict rests on: paired where the arms share two or more seeds."""
    return paired_difference(a, b) or unpaired_difference(a, b)


def excluded(low: float, high: float) -> float:
    """The smallest size of difference an interval ``[low, high]`` of ``a - b`` excludes in
    both directions: ``max(|low|, |high|)`` (inf where a bound is not finite)."""
    if not (math.isfinite(low) and math.isfinite(high)):
        return math.inf
    return max(abs(low), abs(high))


def excluded_text(low: float, high: float, of: tuple[str, float] | None = None,
                  digits: int = 2) -> str:
    """``"no difference larger than 0.012 (9 % of singleres)"`` of an interval of ``a - b``;
    ``of``: the (label, mean) the percentage is of (left out where None or the mean is 0)."""
    bound = excluded(low, high)
    if not math.isfinite(bound):
        return "no bound on the difference (one seed)"
    share = f" ({bound / abs(of[1]):.0%} of {of[0]})" if of is not None and of[1] != 0 else ""
    return f"no difference larger than {bound:.{digits}g}{share}"
