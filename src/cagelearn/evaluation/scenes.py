"""Objects and labelled configurations the pipeline tasks draw from: a dataset's novel (test)
objects, and the paper's named shapes as disk unions."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike
from shapely.geometry import Polygon

from cagelearn.data.objects import ObjectRecord
from cagelearn.data.schema import LabelArrays
from cagelearn.data.store import DatasetStore
from cagelearn.disks import approximate_by_disks
from cagelearn.geometry import Disks
from cagelearn.sampling import Configurations
from cagelearn.shapes import named_shape
from cagelearn.tools import ToolKind, tools_to_disks


@dataclass(frozen=True, eq=False)
class ObjectScenes:
    """One dataset object with its labelled configurations (in dataset order).

    Attributes:
        record: the object (index, id, split, ``a_e``, disks ``(k, 3)``).
        tool_kinds: the dataset's tool kinds (``configs.kind_ids`` index them).
        configs: its ``n`` configurations.
        labels: their labels.
    """

    record: ObjectRecord
    tool_kinds: tuple[ToolKind, ...]
    configs: Configurations
    labels: LabelArrays

    def tool_disks(self, rows: ArrayLike) -> list[Disks]:
        """All tool disks ``(M, 3)`` of each configuration in ``rows``."""
        return [
            tools_to_disks(self.tool_kinds, self.configs.kind_ids[r], self.configs.poses[r])
            for r in np.atleast_1d(np.asarray(rows, dtype=np.int64))
        ]


def split_objects(root: Path, split: str = "test") -> list[ObjectScenes]:
    """The objects of split ``split`` of the dataset at ``root`` with their configurations, in
    object-index order (``ValueError`` if the split is empty)."""
    store = DatasetStore.open(Path(root))
    records = sorted((r for r in store.objects if r.split == split), key=lambda r: r.index)
    if not records:
        splits = sorted({r.split for r in store.objects})
        raise ValueError(f"dataset {root} has no {split!r} objects; its splits: {splits}")
    shard = store.load_all()
    out = []
    for record in records:
        rows = np.flatnonzero(shard.object_index == record.index)
        part = shard.subset(rows)
        out.append(ObjectScenes(record, store.tool_kinds, part.configs, part.labels))
    return out


@dataclass(frozen=True, eq=False)
class NamedObject:
    """A named shape (``cagelearn.shapes.named_shape``) and its disk approximation."""

    name: str
    polygon: Polygon
    disks: Disks
    a_e: float


def named_objects(names: Sequence[str], seed: int) -> list[NamedObject]:
    """The named shapes ``names`` (size drawn with ``seed``) approximated by disks."""
    out = []
    for name in names:
        record = named_shape(name, seed)
        approx = approximate_by_disks(record.polygon)
        out.append(NamedObject(name, record.polygon, approx.disks, float(approx.a_e)))
    return out
