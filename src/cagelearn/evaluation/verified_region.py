"""A placement region the exact labeller has verified: the network proposes, the labeller certifies.

The predicted region of a placement heatmap (:mod:`cagelearn.evaluation.region_rule`) is a
guess; where it is weak, a robot should not trust it. :func:`verify_region` spends a budget of
exact grid labels (:func:`cagelearn.caging.label_batch`) where the guess says they pay most:

1. **seed**: the predicted region's placements, most probable first, a batch at a time, until
   one is certified (in C_cage);
2. **grow**: the unlabelled collision-free grid neighbours (8-neighbourhood) of every certified
   placement, most probable first, until no neighbour is left: the certified blob is then
   exact, bounded by placements the labeller found outside C_cage or in collision;
3. back to 1 for the predicted placements not yet labelled (a region of several blobs).

It stops when the budget is spent or no predicted placement is left unlabelled. The verified
region is the certified placements alone, so it has no false positives. It is ``closed`` when
it certified a placement and every collision-free neighbour of a certified placement was
labelled: each of its blobs is then a whole connected part of the true region; a blob the
prediction missed entirely is missed.
The labels also carry the exact Q_cl of every certified placement. :func:`robust_best` picks
from the tightest of them (the lowest Q_cl) the one that holds best when the object is not
quite where it was seen (:mod:`cagelearn.planning.robustness`): a verified answer to "where
should the last tool go", with its robustness.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from cagelearn.caging.labels import CageLabel
from cagelearn.planning.result import Robustness, holding_key

DEFAULT_BATCH = 32
"""Placements labelled per call of the labeller (one batch of the grid labeller)."""

Labeller = Callable[[NDArray[np.int64]], tuple[NDArray[np.bool_], NDArray[np.float64]]]
"""Exact labels of placements (positions into the heatmap's collision-free placements):
``(in_cage, q_cl)``, each of their shape."""

RobustnessOf = Callable[[NDArray[np.int64]], list[Robustness]]
"""The robustness figures of placements (positions as for :data:`Labeller`), one each."""

ROBUST_CANDIDATES = 4
"""Certified placements of the lowest Q_cl whose robustness :func:`robust_best` measures."""


@dataclass(frozen=True, eq=False)
class VerifiedRegion:
    """The outcome of :func:`verify_region` over a heatmap's ``B`` collision-free placements.

    Attributes:
        certified: ``(B,)`` placements the labeller found in C_cage (the verified region).
        labelled: ``(B,)`` placements the labeller labelled.
        q_cl: ``(B,)`` the labeller's Q_cl where labelled, NaN elsewhere (workspace units).
        closed: a placement is certified and every collision-free grid neighbour of a
            certified placement was labelled.
        exhausted: the budget ran out before the predicted region was labelled.
    """

    certified: NDArray[np.bool_]
    labelled: NDArray[np.bool_]
    q_cl: NDArray[np.float64]
    closed: bool
    exhausted: bool

    @property
    def n_labels(self) -> int:
        """Exact labels spent."""
        return int(self.labelled.sum())


def label_arrays(labels: Sequence[CageLabel]) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
    """``labels`` as a :data:`Labeller` returns them: the ``(B,)`` arrays of C_cage membership
    and Q_cl."""
    return (np.array([lab.in_cage for lab in labels], dtype=bool),
            np.array([lab.q_cl for lab in labels], dtype=np.float64))


def grid_neighbours(idx: NDArray[np.int64], size: int) -> list[NDArray[np.int64]]:
    """Per placement (flat indices ``idx`` into a ``size x size`` grid, ``(B,)``), the
    positions into ``idx`` of its collision-free 8-neighbours."""
    if isinstance(size, bool) or not isinstance(size, int) or size < 1:
        raise ValueError(f"size must be an int >= 1, got {size!r}")
    if idx.size and (idx.min() < 0 or idx.max() >= size * size):
        raise ValueError(f"idx must lie in [0, {size * size}) for a {size} x {size} grid, got "
                         f"[{idx.min()}, {idx.max()}]")
    position = np.full(size * size, -1, dtype=np.int64)
    position[idx] = np.arange(idx.size)
    rows, cols = np.divmod(idx, size)
    out = []
    for r, c in zip(rows, cols, strict=True):
        near = [(r + dr) * size + (c + dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1)
                if (dr or dc) and 0 <= r + dr < size and 0 <= c + dc < size]
        found = position[np.array(near, dtype=np.int64)]
        out.append(found[found >= 0])
    return out


def verify_region(probability: NDArray[np.float64], predicted: NDArray[np.bool_],
                  idx: NDArray[np.int64], size: int, label: Labeller, budget: int,
                  batch: int = DEFAULT_BATCH) -> VerifiedRegion:
    """Certify the C_cage placements of a heatmap with at most ``budget`` exact labels.

    Args:
        probability: ``(B,)`` each collision-free placement's predicted probability of C_cage
            (the order in which placements are labelled).
        predicted: ``(B,)`` the predicted region (where certification starts).
        idx: ``(B,)`` the placements' flat indices into the ``size x size`` grid.
        size: the grid's placements per side.
        label: the exact labeller of placements (:data:`Labeller`).
        budget: the most placements labelled (>= 0).
        batch: placements per labeller call (>= 1).
    """
    n = probability.shape[0]
    if predicted.shape != (n,) or idx.shape != (n,):
        raise ValueError(f"probability, predicted and idx must have one shape (B,), got "
                         f"{probability.shape}, {predicted.shape}, {idx.shape}")
    if isinstance(budget, bool) or not isinstance(budget, int) or budget < 0:
        raise ValueError(f"budget must be an int >= 0, got {budget!r}")
    if isinstance(batch, bool) or not isinstance(batch, int) or batch < 1:
        raise ValueError(f"batch must be an int >= 1, got {batch!r}")
    neighbours = grid_neighbours(idx, size)
    labelled = np.zeros(n, dtype=bool)
    certified = np.zeros(n, dtype=bool)
    q_cl = np.full(n, np.nan)
    seeds = [int(i) for i in np.argsort(-probability, kind="stable") if predicted[i]]

    def take(positions: list[int]) -> None:
        chosen = np.array(positions[: budget - int(labelled.sum())], dtype=np.int64)
        if chosen.size == 0:
            return
        in_cage, q = label(chosen)
        labelled[chosen], certified[chosen], q_cl[chosen] = True, in_cage, q

    while labelled.sum() < budget:
        frontier = {int(j) for i in np.flatnonzero(certified) for j in neighbours[i]
                    if not labelled[j]}
        if frontier:
            take(sorted(frontier, key=lambda j: (-probability[j], j))[:batch])
            continue
        seeds = [i for i in seeds if not labelled[i]]
        if not seeds:
            break
        take(seeds[:batch])
    closed = bool(certified.any()) and all(labelled[neighbours[i]].all()
                                           for i in np.flatnonzero(certified))
    exhausted = bool(any(predicted & ~labelled))
    return VerifiedRegion(certified, labelled, q_cl, closed, exhausted)


class BestPlacement(NamedTuple):
    """:func:`robust_best`'s choice: its ``position`` (into the heatmap's collision-free
    placements) and ``robustness``, beside the robustness of the ``tightest`` certified
    placement (the lowest Q_cl), which it replaces where another of the candidates holds
    under more poses, or under as many with a lower worst Q_cl."""

    position: int
    robustness: Robustness
    tightest: Robustness


def robust_best(region: VerifiedRegion, robustness_of: RobustnessOf,
                candidates: int = ROBUST_CANDIDATES) -> BestPlacement | None:
    """The best certified placement of ``region``, or None if none is certified: of the
    ``candidates`` with the lowest Q_cl, the one with the largest fraction in C_cage under the
    perturbed poses, then the lowest worst Q_cl, then the lowest Q_cl (the planner's robust
    order, :func:`cagelearn.planning.result.holding_key`)."""
    if isinstance(candidates, bool) or not isinstance(candidates, int) or candidates < 1:
        raise ValueError(f"candidates must be an int >= 1, got {candidates!r}")
    certified = np.flatnonzero(region.certified)
    if certified.size == 0:
        return None
    chosen = certified[np.argsort(region.q_cl[certified], kind="stable")[:candidates]]
    figures = robustness_of(chosen)
    if len(figures) != chosen.size:
        raise ValueError(f"robustness_of returned {len(figures)} figures for {chosen.size} "
                         f"placements")

    def key(j: int) -> tuple[float, float, float]:
        return (*holding_key(figures[j]), float(region.q_cl[chosen[j]]))

    j = min(range(chosen.size), key=key)
    return BestPlacement(int(chosen[j]), figures[j], figures[0])
