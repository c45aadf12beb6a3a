"""Judging acquired cages on a query, and Table 2's summary of many queries.

For one query and one retrieval (paper Sec. 8.5): the fraction of collision-free placements
among *all* partial cages of the closest object (top 1) and, averaged per object, of the 5
closest (top 5); the grid labeller's verdict on the best cage of the closest object (top 1) and
on the 5 best cages of each of the 5 closest objects (top 25).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from cagelearn.acquisition.bootstrap import ratio
from cagelearn.acquisition.known import Cages, KnownSet
from cagelearn.acquisition.retrieval import Retrieval
from cagelearn.acquisition.transfer import CageOutcome, collision_free, judge, transfer


def acquired_cages(known: KnownSet, retrieval: Retrieval, n_objects: int, n_cages: int
                   ) -> tuple[Cages, np.ndarray]:
    """The ``n_cages`` best cages of each of the ``n_objects`` closest objects, in the query's
    frame, closest object first; and ``(n,)`` the retrieval rank of each cage's object."""
    parts, ranks = [], []
    for rank, (obj, angle) in enumerate(zip(retrieval.objects[:n_objects],
                                            retrieval.angles[:n_objects], strict=True)):
        part = transfer(known.cages[obj].take(slice(0, n_cages)), float(angle))
        parts.append(part)
        ranks.append(np.full(len(part), rank))
    return Cages.concat(parts), np.concatenate(ranks)


@dataclass(frozen=True)
class QueryScores:
    """One query under one retrieval (or re-ranking).

    Attributes:
        cf_top1, cf_top5: fractions of collision-free transferred partial cages (NaN where not
            measured).
        top1, top25: the labeller's outcomes of the top-1 cage and of the top-25 cages.
        cages: the top-25 cages in the query's frame (the first is the top-1 cage).
    """

    cf_top1: float
    cf_top5: float
    top1: CageOutcome
    top25: CageOutcome
    cages: Cages


def score_retrieval(
    query_disks: ArrayLike,
    known: KnownSet,
    retrieval: Retrieval,
    labeller_options: dict[str, Any],
    n_objects: int = 5,
    n_cages: int = 5,
) -> QueryScores:
    """Table 2's measurements of one query (module docstring)."""
    free = [collision_free(query_disks, known.tool_kinds,
                           transfer(known.cages[obj], float(angle))).mean()
            for obj, angle in zip(retrieval.objects[:n_objects], retrieval.angles[:n_objects],
                                  strict=True)]
    cages, _ = acquired_cages(known, retrieval, n_objects, n_cages)
    outcome = judge(query_disks, known.tool_kinds, cages, **labeller_options)
    return QueryScores(cf_top1=float(free[0]), cf_top5=float(np.mean(free)),
                       top1=outcome.take(slice(0, 1)), top25=outcome, cages=cages)


def score_ranked(query_disks: ArrayLike, known: KnownSet, cages: Cages,
                 labeller_options: dict[str, Any], n_top: int = 25) -> QueryScores:
    """The labeller's verdict on the first cage and the first ``n_top`` of ``cages`` ranked
    best first (no collision-free fractions: NaN)."""
    top = cages.take(slice(0, n_top))
    outcome = judge(query_disks, known.tool_kinds, top, **labeller_options)
    return QueryScores(cf_top1=float("nan"), cf_top5=float("nan"),
                       top1=outcome.take(slice(0, 1)), top25=outcome, cages=top)


RATIO_COLUMNS: tuple[str, ...] = (
    "cf_top1", "cf_top5", "cage_top1", "qcl_top1", "cage_top25", "qcl_top25", "qcl_cage_top1",
    "qcl_cage_top25",
)
"""Table 2's columns that are ratios of per-query sums (:func:`per_query`); the bootstrap
gives each an interval."""


def per_query(scores: Sequence[QueryScores]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Each column of :data:`RATIO_COLUMNS` as ``(numerator, denominator)``, ``(n_queries,)``
    float arrays whose sums' ratio is the column (percentages: numerators times 100).

    ``cf_top1``, ``cf_top5``: the query's fraction (denominator 1; NaN for re-ranked scores);
    ``cage_*``: its cages in C_cage over its cages judged; ``qcl_*``: the sum of Q_cl over its
    collision-free cages with a Q_cl, over their count; ``qcl_cage_*``: the sum over its cages
    in C_cage, over their count. A cage not proposed (planner padding) is not in C_cage and has
    no Q_cl."""
    ones = np.ones(len(scores))
    out = {key: (100 * np.array([getattr(s, key) for s in scores], dtype=np.float64), ones)
           for key in ("cf_top1", "cf_top5")}
    for name in ("top1", "top25"):
        outcomes = [getattr(s, name) for s in scores]
        in_cage = [o.in_cage for o in outcomes]
        measured = [~o.collision & np.isfinite(o.q_cl) for o in outcomes]  # NaN: none proposed
        out[f"cage_{name}"] = (100 * np.array([c.sum() for c in in_cage], dtype=np.float64),
                               np.array([len(o) for o in outcomes], dtype=np.float64))
        out[f"qcl_{name}"] = (
            np.array([o.q_cl[m].sum() for o, m in zip(outcomes, measured, strict=True)]),
            np.array([m.sum() for m in measured], dtype=np.float64))
        out[f"qcl_cage_{name}"] = (
            np.array([o.q_cl[c].sum() for o, c in zip(outcomes, in_cage, strict=True)]),
            np.array([c.sum() for c in in_cage], dtype=np.float64))
    return out


def summarize(scores: Sequence[QueryScores]) -> dict[str, float]:
    """Table 2's row of many queries: ``cf_top1``, ``cf_top5``, ``cage_top1``, ``cage_top25``
    (percentages; the in-C_cage ones over all top-1 / top-25 cages), ``qcl_top1``,
    ``qcl_top25`` (mean Q_cl of the collision-free ones, the paper's reading), ``qcl_cage_top1``,
    ``qcl_cage_top25`` (mean Q_cl of those in C_cage), ``qcl_cage_top1_median`` and
    ``n_queries``; the ratio columns from :func:`per_query`. A query with no cage proposed
    counts as not in C_cage and has no Q_cl."""
    if not scores:
        raise ValueError("summarize needs at least one query's scores")
    row: dict[str, float] = {key: ratio(num, den) for key, (num, den) in per_query(scores).items()}
    caged_top1 = np.concatenate([s.top1.q_cl[s.top1.in_cage] for s in scores])
    row["qcl_cage_top1_median"] = float(np.median(caged_top1)) if caged_top1.size else float("nan")
    row["n_queries"] = len(scores)
    return row
