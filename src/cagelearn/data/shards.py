"""Dataset shards: compact geometry and labels of many configurations, one Parquet file each.

A row is one configuration: the object it surrounds (``object_index`` into the object table), up
to ``MAX_TOOLS`` tools as kind id + pose (tool disks are not stored: ``ToolKind.disks`` rebuilds
them), and its label. Columns (see docs/dataset_format.md)::

    object_index int32 | tool{t}_kind int8, tool{t}_x, tool{t}_y, tool{t}_theta float32 (t < 4)
    | q_cl, eps_col float32 | in_cage, collision bool | labeller uint8 | tolerance float32
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
from numpy.typing import ArrayLike, NDArray

from cagelearn.data.schema import (
    LABEL_FIELDS,
    LabelArrays,
    label_columns,
    labels_from_table,
    read_parquet,
    sha256_file,
    write_parquet,
)
from cagelearn.sampling import MAX_TOOLS, Configurations

__all__ = ["SHARD_SCHEMA", "Shard", "ShardInfo", "read_shard", "sha256_file", "write_shard"]

SHARD_KIND = "shard"
_POSE_AXES = ("x", "y", "theta")

SHARD_SCHEMA = pa.schema(
    [
        pa.field("object_index", pa.int32(), nullable=False),
        *(pa.field(f"tool{t}_kind", pa.int8(), nullable=False) for t in range(MAX_TOOLS)),
        *(
            pa.field(f"tool{t}_{axis}", pa.float32(), nullable=False)
            for t in range(MAX_TOOLS)
            for axis in _POSE_AXES
        ),
        *LABEL_FIELDS,
    ]
)
"""Columns of a shard file, in file order."""


@dataclass(frozen=True)
class ShardInfo:
    """A shard as listed in the manifest: ``file`` relative to the dataset root."""

    file: str
    n_rows: int
    sha256: str

    def __post_init__(self) -> None:
        n = self.n_rows
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise ValueError(f"ShardInfo {self.file!r}: n_rows must be an int >= 0, got {n!r}")
        object.__setattr__(self, "n_rows", int(n))
        sha = self.sha256
        if not (isinstance(sha, str) and len(sha) == 64 and set(sha) <= set("0123456789abcdef")):
            raise ValueError(f"ShardInfo {self.file!r}: sha256 must be 64 hex digits")


@dataclass(frozen=True, eq=False)
class Shard:
    """``n`` labelled configurations: row ``k`` surrounds object ``object_index[k]``."""

    object_index: NDArray[np.int32]
    configs: Configurations
    labels: LabelArrays

    def __post_init__(self) -> None:
        index = np.asarray(self.object_index)
        if index.ndim != 1 or not np.issubdtype(index.dtype, np.integer):
            raise ValueError(f"object_index must be 1-D integers, got {index.dtype} {index.shape}")
        if index.size and not (index.min() >= 0 and index.max() < 2**31):
            lo, hi = index.min(), index.max()
            raise ValueError(f"object_index must lie in [0, 2**31), got [{lo}, {hi}]")
        if not len(self.configs) == len(self.labels) == index.shape[0]:
            raise ValueError(
                f"shard parts differ in length: {index.shape[0]} object indices, "
                f"{len(self.configs)} configurations, {len(self.labels)} labels"
            )
        object.__setattr__(self, "object_index", np.ascontiguousarray(index, np.int32))

    def __len__(self) -> int:
        return self.object_index.shape[0]

    def subset(self, idx: int | slice | ArrayLike) -> Shard:
        """The rows selected by ``idx`` (integer indices, a boolean mask or a slice)."""
        if not isinstance(idx, slice):
            idx = np.atleast_1d(np.asarray(idx))
        return Shard(self.object_index[idx], self.configs.subset(idx), self.labels.subset(idx))

    @staticmethod
    def concat(parts: Sequence[Shard]) -> Shard:
        """The rows of ``parts`` one after the other."""
        if not parts:
            raise ValueError("Shard.concat needs at least one part")
        return Shard(
            object_index=np.concatenate([p.object_index for p in parts]),
            configs=Configurations.concat([p.configs for p in parts]),
            labels=LabelArrays.concat([p.labels for p in parts]),
        )


def write_shard(path: Path, shard: Shard) -> str:
    """Write ``shard`` atomically as a Parquet file; return the file's sha256 (hex)."""
    ids, poses = shard.configs.kind_ids, shard.configs.poses
    columns: dict[str, pa.Array] = {"object_index": pa.array(shard.object_index, pa.int32())}
    for t in range(MAX_TOOLS):
        columns[f"tool{t}_kind"] = pa.array(ids[:, t], pa.int8())
    for t in range(MAX_TOOLS):
        for a, axis in enumerate(_POSE_AXES):
            values = np.ascontiguousarray(poses[:, t, a])
            columns[f"tool{t}_{axis}"] = pa.array(values, pa.float32())
    columns.update(label_columns(shard.labels))
    table = pa.Table.from_pydict(columns, schema=SHARD_SCHEMA)
    dictionary = ["object_index", *(f"tool{t}_kind" for t in range(MAX_TOOLS)), "labeller"]
    return write_parquet(path, table, SHARD_KIND, dictionary=dictionary)


def read_shard(path: Path, sha256: str | None = None) -> Shard:
    """Read and verify a shard (see :func:`cagelearn.data.schema.read_parquet`)."""
    table = read_parquet(path, SHARD_KIND, SHARD_SCHEMA, sha256)

    def column(name: str) -> np.ndarray:
        return table.column(name).to_numpy(zero_copy_only=False)

    ids = np.stack([column(f"tool{t}_kind") for t in range(MAX_TOOLS)], axis=1)
    poses = np.stack(
        [
            np.stack([column(f"tool{t}_{axis}") for axis in _POSE_AXES], axis=1)
            for t in range(MAX_TOOLS)
        ],
        axis=1,
    )
    try:
        return Shard(
            object_index=column("object_index"),
            configs=Configurations(kind_ids=ids.astype(np.int8), poses=poses.astype(np.float32)),
            labels=labels_from_table(table),
        )
    except ValueError as exc:
        raise ValueError(f"{path}: invalid shard contents: {exc}") from exc
