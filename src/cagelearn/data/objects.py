"""The object table of a dataset: one row per object (disks, approximation error, provenance)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
from numpy.typing import NDArray

from cagelearn.data.schema import read_parquet, write_parquet
from cagelearn.geometry import as_disks

OBJECT_TABLE_KIND = "objects"

OBJECT_SCHEMA = pa.schema(
    [
        pa.field("index", pa.int32(), nullable=False),
        pa.field("id", pa.string(), nullable=False),
        pa.field("family", pa.string(), nullable=False),
        pa.field("source", pa.string(), nullable=False),
        pa.field("split", pa.string(), nullable=False),
        pa.field("a_e", pa.float64(), nullable=False),
        pa.field(
            "disks",
            pa.list_(pa.field("disk", pa.list_(pa.float64(), 3), nullable=False)),
            nullable=False,
        ),
    ]
)
"""Columns of the object table; ``disks`` holds each object's ``(k, 3)`` rows of ``x, y, r``."""


@dataclass(frozen=True, eq=False)
class ObjectRecord:
    """One object of a dataset.

    Attributes:
        index: the object's number, referred to by the shards' ``object_index`` (unique, >= 0).
        id: a stable name (e.g. ``"font/DejaVuSans/g"``).
        family: the shape family (e.g. ``"polygon"``, ``"glyph"``).
        source: where the shape came from (e.g. ``"procedural"``, ``"font"``, ``"image"``).
        split: the dataset split it belongs to (e.g. ``"train"``, ``"val"``, ``"test"``).
        a_e: approximation error ``(A_org - A_app) / A_org`` of its disk union.
        disks: the disk union at the identity pose, float64 ``(k, 3)`` of ``x, y, r`` (units).
    """

    index: int
    id: str
    family: str
    source: str
    split: str
    a_e: float
    disks: NDArray[np.float64]

    def __post_init__(self) -> None:
        if not 0 <= int(self.index) < 2**31:
            raise ValueError(f"object index must lie in [0, 2**31), got {self.index}")
        if not np.isfinite(self.a_e):
            raise ValueError(f"object {self.index}: a_e must be finite, got {self.a_e}")
        for name in ("id", "family", "source", "split"):
            if not isinstance(getattr(self, name), str):
                raise ValueError(f"object {self.index}: {name} must be a str")
        object.__setattr__(self, "index", int(self.index))
        object.__setattr__(self, "a_e", float(self.a_e))
        object.__setattr__(self, "disks", as_disks(self.disks, f"object {self.index} disks"))


def _check_unique(indices: list[int], where: str) -> None:
    if len(set(indices)) != len(indices):
        values, counts = np.unique(indices, return_counts=True)
        dup = values[counts > 1][:5].tolist()
        raise ValueError(f"{where}: object indices must be unique; repeated: {dup}")


def write_object_table(path: Path, records: Sequence[ObjectRecord]) -> str:
    """Write ``records`` (unique indices) atomically as a Parquet table; return its sha256."""
    indices = [rec.index for rec in records]
    _check_unique(indices, "object table")
    counts = np.array([rec.disks.shape[0] for rec in records], dtype=np.int32)
    offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int32)
    flat = np.concatenate([rec.disks for rec in records]) if records else np.zeros((0, 3))
    disk_rows = pa.FixedSizeListArray.from_arrays(pa.array(flat.reshape(-1)), 3)
    disks_type = OBJECT_SCHEMA.field("disks").type
    columns = {
        "index": pa.array(indices, pa.int32()),
        **{
            name: pa.array([getattr(rec, name) for rec in records], pa.string())
            for name in ("id", "family", "source", "split")
        },
        "a_e": pa.array([rec.a_e for rec in records], pa.float64()),
        "disks": pa.ListArray.from_arrays(pa.array(offsets), disk_rows, type=disks_type),
    }
    table = pa.Table.from_pydict(columns, schema=OBJECT_SCHEMA)
    return write_parquet(path, table, OBJECT_TABLE_KIND, dictionary=["family", "source", "split"])


def read_object_table(path: Path, sha256: str | None = None) -> list[ObjectRecord]:
    """Read and verify an object table (see :func:`cagelearn.data.schema.read_parquet`)."""
    table = read_parquet(path, OBJECT_TABLE_KIND, OBJECT_SCHEMA, sha256)
    disks = table.column("disks").combine_chunks()
    offsets = np.concatenate([[0], np.cumsum(disks.value_lengths().to_numpy())])
    flat = disks.flatten().flatten().to_numpy().reshape(-1, 3)
    text = {name: table.column(name).to_pylist() for name in ("id", "family", "source", "split")}
    indices = table.column("index").to_numpy()
    _check_unique(indices.tolist(), str(path))
    a_e = table.column("a_e").to_numpy()
    try:
        return [
            ObjectRecord(
                index=int(indices[k]),
                id=text["id"][k],
                family=text["family"][k],
                source=text["source"][k],
                split=text["split"][k],
                a_e=float(a_e[k]),
                disks=flat[offsets[k] : offsets[k + 1]].copy(),
            )
            for k in range(table.num_rows)
        ]
    except ValueError as exc:
        raise ValueError(f"{path}: invalid object record: {exc}") from exc
