"""The known objects of cage acquisition: objects of a dataset split and their partial cages.

A known object's *partial cages* are its labelled configurations in C_cage, best first: by
Q_cl ascending (a narrower gate is a better cage), ties (complete cages, Q_cl = 0) broken by
the larger collision offset ``eps_col``. Objects without any partial cage cannot lend one and
are left out.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from cagelearn.data.store import DatasetStore
from cagelearn.geometry import Disks
from cagelearn.render import render_object
from cagelearn.tools import ToolKind


@dataclass(frozen=True)
class Cages:
    """``n`` tool configurations (best first where they are a known object's partial cages).

    Attributes:
        kind_ids: ``(n, T)`` int indices into the tool kinds; -1 = no tool.
        poses: ``(n, T, 3)`` float64 ``x, y, theta`` per tool (workspace units, radians).
        q_cl, eps_col: ``(n,)`` the labels on the object they were made for (workspace units).
    """

    kind_ids: NDArray[np.int64]
    poses: NDArray[np.float64]
    q_cl: NDArray[np.float64]
    eps_col: NDArray[np.float64]

    def __len__(self) -> int:
        return self.kind_ids.shape[0]

    def take(self, idx: slice | NDArray[np.int64]) -> Cages:
        """The cages selected by ``idx`` (a slice or integer indices)."""
        return Cages(self.kind_ids[idx], self.poses[idx], self.q_cl[idx], self.eps_col[idx])

    @staticmethod
    def concat(parts: Sequence[Cages]) -> Cages:
        """The cages of ``parts`` one after the other (at least one part)."""
        if not parts:
            raise ValueError("Cages.concat needs at least one part")
        return Cages(*(np.concatenate([getattr(p, f) for p in parts])
                       for f in ("kind_ids", "poses", "q_cl", "eps_col")))


@dataclass(frozen=True)
class KnownSet:
    """Known objects with their partial cages.

    Attributes:
        indices, ids, families: the objects' dataset indices, ids and shape families (``K``).
        disks: each object's disks ``(M_k, 3)`` at its identity pose.
        images: ``(K, 256, 256)`` float32 object images (:func:`cagelearn.render.render_object`).
        cages: each object's partial cages, best first (at least one each).
        tool_kinds: the tool kinds the cages' kind ids index.
    """

    indices: NDArray[np.int64]
    ids: list[str]
    families: list[str]
    disks: list[Disks]
    images: NDArray[np.float32]
    cages: list[Cages]
    tool_kinds: tuple[ToolKind, ...]

    def __len__(self) -> int:
        return len(self.ids)


def best_first(q_cl: NDArray, eps_col: NDArray) -> NDArray[np.int64]:
    """Order of configurations best first: Q_cl ascending, then ``eps_col`` descending."""
    return np.lexsort((-np.asarray(eps_col), np.asarray(q_cl)))


def known_set(store: DatasetStore, split: str = "train") -> KnownSet:
    """The objects of ``split`` in ``store`` that have partial cages, with those cages.

    Raises ``ValueError`` if no object of ``split`` has one.
    """
    shard = store.load_all()
    caged = shard.labels.in_cage
    rows_by_object: dict[int, NDArray[np.int64]] = {}
    rows = np.flatnonzero(caged)
    objects = shard.object_index[rows]
    for index in np.unique(objects):
        rows_by_object[int(index)] = rows[objects == index]
    records = [r for r in store.objects if r.split == split and r.index in rows_by_object]
    if not records:
        raise ValueError(f"no object of split {split!r} in {store.root} has a partial cage")
    cages = []
    for rec in records:
        r = rows_by_object[rec.index]
        q_cl = shard.labels.q_cl[r].astype(np.float64)
        eps_col = shard.labels.eps_col[r].astype(np.float64)
        order = r[best_first(q_cl, eps_col)]
        cages.append(Cages(
            kind_ids=shard.configs.kind_ids[order].astype(np.int64),
            poses=shard.configs.poses[order].astype(np.float64),
            q_cl=shard.labels.q_cl[order].astype(np.float64),
            eps_col=shard.labels.eps_col[order].astype(np.float64),
        ))
    return KnownSet(
        indices=np.array([r.index for r in records], dtype=np.int64),
        ids=[r.id for r in records],
        families=[r.family for r in records],
        disks=[r.disks for r in records],
        images=np.stack([render_object(r.disks) for r in records]),
        cages=cages,
        tool_kinds=store.tool_kinds,
    )
