"""A torch ``Dataset`` of network inputs rendered from a shard's geometry.

Item ``i`` is row ``rows[i]`` of a :class:`~cagelearn.data.shards.Shard`, rotated by
``rotations[i] * 90°`` about the workspace centre::

    image:  torch.float32 (2, 64, 64)   channel 0 the object, channel 1 the tools
    target: {"in_cage": float32 (), "q_cl": float32 (), "eps_col": float32 (),
             "object_index": int64 ()}

The default ``collate_fn`` stacks these into ``(B, 2, 64, 64)`` and ``(B,)`` tensors. Labels are
invariant under rotating the whole scene, so only the image turns (``np.rot90``, exact on the
symmetric pixel grid). The object channel is rendered once per object and cached (16 KiB per
object and process); the tool channel is rendered on the fly, a whole batch at a time when the
DataLoader asks through ``__getitems__``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import torch
from numpy.typing import ArrayLike, NDArray
from torch.utils.data import Dataset

from cagelearn.data.shards import Shard
from cagelearn.data.store import DatasetStore
from cagelearn.geometry import as_disks
from cagelearn.render import (
    NETWORK_INPUT_SIZE,
    padded_tool_disks,
    render_disks,
    render_disks_batch,
)
from cagelearn.tools import ToolKind

Target = dict[str, torch.Tensor]


class CageDataset(Dataset[tuple[torch.Tensor, Target]]):
    """Rendered configurations of ``shard`` (see the module docstring for the item layout).

    Args:
        object_disks: disks ``(k, 3)`` of every object that ``shard.object_index`` refers to.
        shard: the configurations and labels.
        tool_kinds: the kinds that ``shard.configs.kind_ids`` index.
        rows: shard rows to use, in item order (default: all rows).
        rotations: per-item number of counter-clockwise quarter turns in {0, 1, 2, 3}
            (default: none).
    """

    def __init__(
        self,
        object_disks: Mapping[int, ArrayLike],
        shard: Shard,
        tool_kinds: Sequence[ToolKind],
        rows: ArrayLike | None = None,
        rotations: ArrayLike | None = None,
    ) -> None:
        n = len(shard)
        picked = np.arange(n) if rows is None else np.asarray(rows)
        in_range = picked.size == 0 or (picked.min() >= 0 and picked.max() < n)
        if picked.ndim != 1 or not np.issubdtype(picked.dtype, np.integer) or not in_range:
            raise ValueError(f"rows must be 1-D integer indices into the shard's {n} rows")
        self.rows = picked.astype(np.int64)
        k = np.zeros(self.rows.shape[0], np.int64) if rotations is None else np.asarray(rotations)
        if k.shape != self.rows.shape or not np.isin(k, (0, 1, 2, 3)).all():
            raise ValueError(f"rotations must hold one value in {{0, 1, 2, 3}} per row ({n} rows)")
        self.rotations = k.astype(np.int64)
        missing = set(np.unique(shard.object_index[self.rows]).tolist()) - set(object_disks)
        if missing:
            raise ValueError(f"object_disks lacks objects {sorted(missing)[:5]}")
        self.object_disks = {
            int(i): as_disks(d, f"object_disks[{i}]") for i, d in object_disks.items()
        }
        self.shard = shard
        self.tool_kinds = tuple(tool_kinds)
        self._object_images: dict[int, NDArray[np.float32]] = {}

    @classmethod
    def from_store(
        cls, store: DatasetStore, rows: ArrayLike | None = None, rotations: ArrayLike | None = None
    ) -> CageDataset:
        """The dataset of all shards of ``store`` (``rows`` index their concatenation)."""
        return cls(store.object_disks(), store.load_all(), store.tool_kinds, rows, rotations)

    def __len__(self) -> int:
        return self.rows.shape[0]

    def object_image(self, object_index: int) -> NDArray[np.float32]:
        """The object channel ``(64, 64)`` of object ``object_index``, rendered once."""
        image = self._object_images.get(object_index)
        if image is None:
            image = render_disks(self.object_disks[object_index])
            self._object_images[object_index] = image
        return image

    def images(self, items: ArrayLike) -> NDArray[np.float32]:
        """Network inputs ``(B, 2, 64, 64)`` of ``items``, rotated.

        Rendered on the calling thread (``parallel=False``, safe in forked DataLoader workers).
        """
        idx = np.asarray(items, dtype=np.int64).reshape(-1)
        rows = self.rows[idx]
        configs = self.shard.configs
        disks, counts = padded_tool_disks(
            self.tool_kinds, configs.kind_ids[rows], configs.poses[rows]
        )
        images = np.empty((idx.shape[0], 2, NETWORK_INPUT_SIZE, NETWORK_INPUT_SIZE), np.float32)
        images[:, 1] = render_disks_batch(disks, counts, parallel=False)
        for b, obj in enumerate(self.shard.object_index[rows]):
            images[b, 0] = self.object_image(int(obj))
        turns = self.rotations[idx]
        for k in (1, 2, 3):
            images[turns == k] = np.rot90(images[turns == k], k, axes=(2, 3))
        return images

    def __getitems__(self, items: Sequence[int]) -> list[tuple[torch.Tensor, Target]]:
        """Items ``items`` rendered as one batch (the DataLoader calls this per batch)."""
        images = torch.from_numpy(self.images(items))
        rows = self.rows[np.asarray(items, dtype=np.int64)]
        labels = self.shard.labels
        columns = {
            "in_cage": torch.from_numpy(labels.in_cage[rows].astype(np.float32)),
            "q_cl": torch.from_numpy(labels.q_cl[rows]),
            "eps_col": torch.from_numpy(labels.eps_col[rows]),
            "object_index": torch.from_numpy(self.shard.object_index[rows].astype(np.int64)),
        }
        return [
            (images[b], {name: value[b] for name, value in columns.items()})
            for b in range(len(rows))
        ]

    def __getitem__(self, i: int) -> tuple[torch.Tensor, Target]:
        return self.__getitems__([i])[0]

    def __getstate__(self) -> dict[str, Any]:
        """Pickle without the image cache (each DataLoader worker renders its own)."""
        state = self.__dict__.copy()
        state["_object_images"] = {}
        return state
