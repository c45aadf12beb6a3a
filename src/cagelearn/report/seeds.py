"""Runs that differ only by seed: mean, sd and a 95 % Student-t interval of a metric.

A sweep over ``seed`` gives, per cell of the grid, several runs whose configs (and config-group
choices) are the same but for ``seed``; :func:`group_by_config` finds those cells and
:func:`summarize` turns a metric of one cell into a :class:`SeedSummary`. Runs of other
configurations are never pooled: asking for one summary over them is refused naming the keys
that differ, and so is a seed that occurs twice. Two summaries :func:`resolve` a comparison only
when their intervals do not overlap (:mod:`.differences` pairs them by seed where it can).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import stats

from cagelearn.config_keys import with_added_keys
from cagelearn.report.runs import Run

SEED_KEY = "seed"
IGNORED_KEYS = frozenset({SEED_KEY, "ckpt_path", "tags"})
"""Config keys that do not decide a run's numbers (``ckpt_path``: where a resumed run restarted
from; it ends at the same state)."""

CONFIDENCE = 0.95


def flatten(config: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"a.b.c": value}`` of a nested config (lists as tuples)."""
    out: dict[str, Any] = {}
    for key, value in config.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(flatten(value, f"{name}."))
        else:
            out[name] = tuple(value) if isinstance(value, list) else value
    return out


def run_settings(run: Run) -> dict[str, Any]:
    """The run's flattened config and its config-group choices (``choices.data`` ...): the
    written config keeps interpolations such as ``${hydra:runtime.choices.data}``, so runs of
    other choices (PC-general, PC-band) can have the same config. Keys added to ``conf/`` after
    a run was made count at the value that reproduces it (:mod:`cagelearn.config_keys`)."""
    return {**with_added_keys(flatten(run.config)),
            **{f"choices.{k}": v for k, v in run.choices.items()}}


def config_key(run: Run) -> tuple[tuple[str, str], ...]:
    """The run's settings less :data:`IGNORED_KEYS`, as a sorted hashable key."""
    flat = run_settings(run)
    return tuple(sorted((k, repr(v)) for k, v in flat.items() if k not in IGNORED_KEYS))


def differing_keys(runs: Sequence[Run]) -> list[str]:
    """The settings (:func:`run_settings` less :data:`IGNORED_KEYS`) whose values are not the
    same in all runs."""
    flats = [run_settings(r) for r in runs]
    keys = set().union(*flats) - IGNORED_KEYS
    return sorted(k for k in keys if len({repr(f.get(k, "<missing>")) for f in flats}) > 1)


def group_by_config(runs: Iterable[Run]) -> list[list[Run]]:
    """The runs grouped by config less the seed, groups in first-run order."""
    groups: dict[tuple[tuple[str, str], ...], list[Run]] = {}
    for run in runs:
        groups.setdefault(config_key(run), []).append(run)
    return list(groups.values())


@dataclass(frozen=True)
class SeedSummary:
    """A metric over ``n`` seeds: ``mean``, sample ``sd`` and the 95 % Student-t interval
    ``[low, high]`` of the mean (NaN for one seed); ``values`` in ``seeds`` order."""

    n: int
    mean: float
    sd: float
    low: float
    high: float
    seeds: tuple[int, ...]
    values: tuple[float, ...]

    def text(self, digits: int = 4, with_n: bool = True) -> str:
        """``mean ± half-width (n=..)``, or the single value for one seed (``with_n=False``:
        without the ``(n=..)``)."""
        n = f" (n={self.n})" if with_n else ""
        if self.n < 2:
            return f"{self.mean:.{digits}g}{n}"
        return f"{self.mean:.{digits}g} ± {(self.high - self.low) / 2:.2g}{n}"


def t_interval(values: Sequence[float], confidence: float = CONFIDENCE
               ) -> tuple[float, float, float, float]:
    """``(mean, sd, low, high)``: the sample mean and sd and the Student-t interval of the mean
    at ``confidence`` (NaN bounds for fewer than two values)."""
    x = np.asarray(values, dtype=np.float64)
    if x.size == 0:
        raise ValueError("no values to summarize")
    mean = float(x.mean())
    if x.size < 2:
        return mean, math.nan, math.nan, math.nan
    sd = float(x.std(ddof=1))
    half = float(stats.t.ppf(0.5 + confidence / 2, x.size - 1)) * sd / math.sqrt(x.size)
    return mean, sd, mean - half, mean + half


def summarize(runs: Sequence[Run], metric: str) -> SeedSummary:
    """``metric`` over ``runs``, which must differ by seed only (``ValueError`` naming the keys
    that differ, a duplicated seed, or a run without the metric)."""
    if not runs:
        raise ValueError("no runs to summarize")
    differ = differing_keys(runs)
    if differ:
        raise ValueError(f"runs differ in more than the seed: {', '.join(differ)}; "
                         "aggregate each configuration on its own")
    seeds = check_seed_list([r.config[SEED_KEY] for r in runs])
    values = []
    for run in runs:
        value = run.metrics.get(metric)
        if value is None:
            raise ValueError(f"{run.job_dir} has no metric {metric!r}")
        values.append(float(value))
    order = np.argsort(seeds, kind="stable")
    mean, sd, low, high = t_interval(values)
    return SeedSummary(len(runs), mean, sd, low, high, tuple(seeds[i] for i in order),
                       tuple(values[i] for i in order))


def direction(low: float, high: float) -> str:
    """What an interval of ``a - b`` says: ``"a < b"`` below 0, ``"a > b"`` above 0, else
    (it holds 0, or a bound is NaN) ``"unresolved"``."""
    if high < 0:
        return "a < b"
    if low > 0:
        return "a > b"
    return "unresolved"


def unpaired_bounds(a: SeedSummary, b: SeedSummary) -> tuple[float, float]:
    """``(a.low - b.high, a.high - b.low)``: the values of ``a - b`` the two intervals allow
    (NaN for a summary of one seed); it excludes 0 exactly where the intervals separate."""
    return a.low - b.high, a.high - b.low


def resolve(a: SeedSummary, b: SeedSummary) -> str:
    """``"a < b"``, ``"a > b"`` when the intervals separate, else ``"unresolved"`` (also for a
    summary of one seed)."""
    return direction(*unpaired_bounds(a, b))


def check_seed_list(seeds: Sequence[int]) -> list[int]:
    """``seeds`` as ints; ``ValueError`` naming any seed given twice."""
    values = [int(s) for s in seeds]
    duplicated = sorted({s for s in values if values.count(s) > 1})
    if duplicated:
        raise ValueError(f"bad seed list {list(seeds)}: seed(s) {duplicated} repeat")
    return values

