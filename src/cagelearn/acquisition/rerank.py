"""Letting the trained networks choose among transferred cages (beyond the paper).

The candidates are the ``n_cages`` best partial cages of each of the ``n_objects`` closest known
objects, turned into the query's frame, in the retrieval's order (closest object first, its best
known cages first). CageMaskNN and CageClearanceNN score each on the query. The collision-free
candidates come first (an exact, cheap test: the networks were trained on collision-free scenes
only, so they cannot be asked); within each group those the mask network calls caged
(``p_cage >= threshold``) come first, ordered ``by``:

* ``"clearance"``: narrowest predicted gate (lowest CageClearanceNN Q_cl) first;
* ``"retrieval"``: in the retrieval's order (the mask network only filters);

then the rest by ``p_cage``, highest first.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cagelearn.acquisition.known import Cages, KnownSet
from cagelearn.acquisition.retrieval import Retrieval
from cagelearn.acquisition.scoring import acquired_cages
from cagelearn.acquisition.transfer import collision_free, tool_disk_list

if TYPE_CHECKING:
    from cagelearn.pipeline import CagePipeline


@dataclass(frozen=True)
class Ranked:
    """Candidate cages in the query's frame, best first by the networks.

    Attributes:
        cages: the candidates (labels: those on the known object they came from).
        object_rank: ``(n,)`` the retrieval rank of each candidate's known object.
        free: ``(n,)`` the candidate's tools keep clear of the query.
        p_cage, q_cl: ``(n,)`` the networks' verdict on the query (``q_cl = -1``: not caged).
    """

    cages: Cages
    object_rank: NDArray[np.int64]
    free: NDArray[np.bool_]
    p_cage: NDArray[np.float64]
    q_cl: NDArray[np.float64]

    def __len__(self) -> int:
        return len(self.cages)


ORDERS = ("clearance", "retrieval")
"""How the candidates the mask network calls caged are ordered (module docstring)."""


def network_order(free: NDArray[np.bool_], p_cage: NDArray[np.float64],
                  q_cl: NDArray[np.float64], threshold: float, by: str = "clearance"
                  ) -> NDArray[np.int64]:
    """Best-first order of candidates given in retrieval order (module docstring):
    collision-free first; then caged (``p_cage >= threshold``) by predicted Q_cl ascending
    (``by="clearance"``) or in the given order (``by="retrieval"``); then by ``p_cage``
    descending."""
    if by not in ORDERS:
        raise ValueError(f"by must be one of {ORDERS}, got {by!r}")
    caged = p_cage >= threshold
    given = np.arange(len(p_cage), dtype=np.float64)
    key = np.where(caged, q_cl if by == "clearance" else given, -p_cage)
    return np.lexsort((given, key, ~caged, ~free))


def rerank(
    query_disks: ArrayLike,
    known: KnownSet,
    retrieval: Retrieval,
    pipeline: CagePipeline,
    n_objects: int = 5,
    n_cages: int = 20,
    by: str = "clearance",
) -> Ranked:
    """The candidates of ``retrieval`` ordered best first (module docstring)."""
    cages, ranks = acquired_cages(known, retrieval, n_objects, n_cages)
    free = collision_free(query_disks, known.tool_kinds, cages)
    p_cage, q_cl = pipeline.evaluate_batch(query_disks, tool_disk_list(known.tool_kinds, cages))
    order = network_order(free, p_cage, q_cl, pipeline.threshold, by)
    return Ranked(cages.take(order), ranks[order], free[order], p_cage[order], q_cl[order])
