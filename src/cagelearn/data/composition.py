"""Which configurations, rotated how, make up the training and evaluation sets (pure NumPy).

A *composition* is a pair of equal-length arrays: ``rows`` (indices into a dataset's
concatenated shards, repeats allowed) and ``rotations`` (counter-clockwise quarter turns in
{0, 1, 2, 3}), exactly what :class:`cagelearn.data.torch_dataset.CageDataset` takes. Every
function here is a pure function of labels, candidate rows and a ``numpy.random.Generator``: the
same inputs and generator state give bit-identical outputs. See docs/training_data.md.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

SPLITS: tuple[str, ...] = ("train", "val", "test")
"""The object splits of a dataset (``ObjectRecord.split``)."""

QUARTER_TURNS = 4


def check_fraction(name: str, value: float) -> float:
    """``value`` as a float if it lies strictly between 0 and 1, else ``ValueError`` naming it."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not 0 < value < 1:
        raise ValueError(f"{name} must lie strictly between 0 and 1, got {value!r}")
    return float(value)


@dataclass(frozen=True, eq=False)
class Composition:
    """Items of a set: shard row ``rows[i]`` turned by ``rotations[i] * 90°`` (int64 ``(n,)``)."""

    rows: NDArray[np.int64]
    rotations: NDArray[np.int64]

    def __post_init__(self) -> None:
        rows = np.asarray(self.rows, dtype=np.int64)
        turns = np.asarray(self.rotations, dtype=np.int64)
        if rows.ndim != 1 or turns.shape != rows.shape:
            raise ValueError(f"rows {rows.shape} and rotations {turns.shape} must be equal 1-D")
        object.__setattr__(self, "rows", rows)
        object.__setattr__(self, "rotations", turns)

    def __len__(self) -> int:
        return self.rows.shape[0]


def objects_by_split(object_splits: Mapping[int, str]) -> dict[str, NDArray[np.int64]]:
    """Sorted object indices of each of :data:`SPLITS`, from ``{object index: split name}``."""
    unknown = sorted(set(object_splits.values()) - set(SPLITS))
    if unknown:
        raise ValueError(f"object_splits holds unknown split names {unknown}; known: {SPLITS}")
    return {
        name: np.array(sorted(i for i, s in object_splits.items() if s == name), dtype=np.int64)
        for name in SPLITS
    }


def subset_objects(
    objects: ArrayLike,
    n_objects: int | None,
    rng: np.random.Generator,
    eligible: ArrayLike | None = None,
) -> NDArray[np.int64]:
    """``n_objects`` of ``objects`` (all if None), sorted: the first ``n_objects`` of a
    permutation of ``objects`` drawn from ``rng`` that are in ``eligible`` (default: every
    object), so for one generator state a smaller subset is contained in every larger one.
    Skipping the ineligible ones of one permutation draws uniformly among the eligible, and a
    subset whose objects are all eligible is the one drawn without ``eligible``."""
    pool = np.unique(np.asarray(objects, dtype=np.int64))
    if n_objects is None:
        return pool
    order = pool[rng.permutation(pool.shape[0])]
    if eligible is not None:
        order = order[np.isin(order, np.asarray(eligible, dtype=np.int64))]
    if not 0 < n_objects <= order.shape[0]:
        among = "" if eligible is None else f" ({order.shape[0]} of {pool.shape[0]} eligible)"
        raise ValueError(f"n_objects must lie in [1, {order.shape[0]}]{among}, got {n_objects}")
    return np.sort(order[:n_objects])


def oversampled_train(
    in_cage: NDArray[np.bool_],
    rows: ArrayLike,
    cage_ratio: float,
    rotations: bool,
    rng: np.random.Generator,
    near_boundary: NDArray[np.bool_] | None = None,
) -> Composition:
    """Training set of ``rows`` in which C_cage makes ``cage_ratio`` of the items.

    All ``N`` non-cage rows appear once; ``M = ceil(cage_ratio / (1 - cage_ratio) * N)`` cage
    items follow, cycling through a permutation (from ``rng``) of the ``P`` cage rows: item ``m``
    is cage row ``perm[m % P]`` turned by ``(m // P) % 4`` quarter turns (0 without ``rotations``),
    so a row repeats as a rotated copy before it repeats exactly. If ``M < P`` the first ``M``
    rows of the permutation are used. With ``rotations`` the non-cage rows get uniform random
    quarter turns too, so the orientation does not give the class away; without, they are not
    turned. ``in_cage`` is indexed by shard row.

    ``near_boundary`` (indexed by shard row) marks near-boundary moves (``data_gen``'s
    ``boundary_children``): their non-cage rows are repeated ``max(1, round(M0 / P))`` times,
    ``M0`` being the cage items without the repeats, i.e. about as often as the C_cage rows, so
    the near-boundary rows keep their own class balance instead of being outnumbered by
    oversampled cages; ``N`` and ``M`` count the repeats. None or no marked row: as above, bit
    for bit.
    """
    cage_ratio = check_fraction("cage_ratio", cage_ratio)
    rows = np.asarray(rows, dtype=np.int64)
    cage, free = rows[in_cage[rows]], rows[~in_cage[rows]]
    if cage.size == 0 or free.size == 0:
        raise ValueError(
            f"needs both classes, got {cage.size} C_cage and {free.size} other rows "
            f"among {rows.size} candidate rows"
        )
    odds = cage_ratio / (1.0 - cage_ratio)
    n_cage = math.ceil(odds * free.size)
    hard = free[near_boundary[free]] if near_boundary is not None else free[:0]
    if hard.size:
        free = np.concatenate([free, np.tile(hard, max(1, round(n_cage / cage.size)) - 1)])
        n_cage = math.ceil(odds * free.size)
    m = np.arange(n_cage)
    cage_rows = rng.permutation(cage)[m % cage.size]
    cage_turns = (m // cage.size) % QUARTER_TURNS if rotations else np.zeros(n_cage, np.int64)
    free_turns = (
        rng.integers(0, QUARTER_TURNS, free.size) if rotations else np.zeros(free.size, np.int64)
    )
    return Composition(
        rows=np.concatenate([free, cage_rows]), rotations=np.concatenate([free_turns, cage_turns])
    )


def balanced_eval(
    in_cage: NDArray[np.bool_], rows: ArrayLike, cage_fraction: float, rng: np.random.Generator
) -> Composition:
    """Evaluation set of ``rows``: every cage row plus ``round(P * (1 - f) / f)`` non-cage rows
    drawn from ``rng`` without replacement (``f = cage_fraction``, so ``P`` of them at 0.5),
    sorted by row, unrotated. ``in_cage`` is indexed by shard row."""
    cage_fraction = check_fraction("cage_fraction", cage_fraction)
    rows = np.asarray(rows, dtype=np.int64)
    cage, free = rows[in_cage[rows]], rows[~in_cage[rows]]
    n_free = round(cage.size * (1.0 - cage_fraction) / cage_fraction)
    if cage.size == 0 or n_free > free.size:
        raise ValueError(
            f"cannot make {cage_fraction:g} of the set C_cage from {cage.size} C_cage and "
            f"{free.size} other rows among {rows.size} candidate rows"
        )
    picked = rng.choice(free, n_free, replace=False)
    chosen = np.sort(np.concatenate([cage, picked]))
    return Composition(rows=chosen, rotations=np.zeros(chosen.size, np.int64))


def cage_only(in_cage: NDArray[np.bool_], rows: ArrayLike, rotations: bool) -> Composition:
    """The C_cage rows among ``rows`` (the clearance task), with all four quarter turns of each
    (row-major: row r at 0, 1, 2, 3 turns, then the next row) if ``rotations``, else unrotated."""
    rows = np.asarray(rows, dtype=np.int64)
    cage = rows[in_cage[rows]]
    if cage.size == 0:
        raise ValueError(f"no C_cage rows among {rows.size} candidate rows")
    turns = QUARTER_TURNS if rotations else 1
    return Composition(
        rows=np.repeat(cage, turns), rotations=np.tile(np.arange(turns, dtype=np.int64), cage.size)
    )
