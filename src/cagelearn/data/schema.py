"""On-disk primitives of the dataset format: label arrays, Parquet options, checksummed files.

Every file of a dataset is written through :func:`write_parquet` / :func:`atomic_write_bytes`
(fixed writer options, no timestamps: the same data gives the same bytes) and read back through
:func:`read_parquet` (sha256 checked when known, page CRCs checked, schema checked). See
docs/dataset_format.md.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import secrets
from collections.abc import Sequence
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from numpy.typing import ArrayLike, NDArray

from cagelearn.caging.labels import CageLabel

FORMAT_VERSION: int = 1
"""Version of the on-disk layout; readers refuse files written with another version."""

LABELLER_CODES: dict[str, int] = {"none": 0, "grid": 1, "rrt": 2}
"""Stored code of each labeller (``CageLabel.method``); ``none`` marks an unlabelled row."""

_FORMAT_KEY = b"cagelearn.format"
_VERSION_KEY = b"cagelearn.format_version"


@dataclass(frozen=True, eq=False)
class LabelArrays:
    """Labels of ``n`` configurations, one entry per configuration (see ``CageLabel``).

    ``q_cl``, ``eps_col`` and ``tolerance`` are in workspace units (float32); ``labeller`` holds
    :data:`LABELLER_CODES` values (uint8). Inputs are converted to these dtypes.
    """

    q_cl: NDArray[np.float32]
    eps_col: NDArray[np.float32]
    in_cage: NDArray[np.bool_]
    collision: NDArray[np.bool_]
    labeller: NDArray[np.uint8]
    tolerance: NDArray[np.float32]

    def __post_init__(self) -> None:
        codes = np.asarray(self.labeller)
        bad = ~np.isin(codes, list(LABELLER_CODES.values()))
        if bad.any():
            raise ValueError(f"labels.labeller holds unknown codes {np.unique(codes[bad])}")
        if np.ndim(self.q_cl) != 1:
            raise ValueError(f"labels.q_cl must be 1-D, got shape {np.shape(self.q_cl)}")
        n = np.shape(self.q_cl)[0]
        for f in fields(self):
            raw = np.asarray(getattr(self, f.name))
            if raw.shape != (n,):
                raise ValueError(f"labels.{f.name} must have shape ({n},), got {raw.shape}")
            dtype = np.dtype(_LABEL_DTYPES[f.name])
            if (dtype == np.bool_) != (raw.dtype == np.bool_):
                raise ValueError(f"labels.{f.name} must be {dtype}-like, got dtype {raw.dtype}")
            object.__setattr__(self, f.name, np.ascontiguousarray(raw, dtype))

    def __len__(self) -> int:
        return self.q_cl.shape[0]

    @staticmethod
    def from_labels(labels: Sequence[CageLabel]) -> LabelArrays:
        """Pack a sequence of ``CageLabel`` (``method`` must be a key of LABELLER_CODES)."""
        bad = {lab.method for lab in labels} - LABELLER_CODES.keys()
        if bad:
            raise ValueError(f"unknown labeller {sorted(bad)}; known: {sorted(LABELLER_CODES)}")
        return LabelArrays(
            q_cl=np.array([lab.q_cl for lab in labels], dtype=np.float32),
            eps_col=np.array([lab.eps_col for lab in labels], dtype=np.float32),
            in_cage=np.array([lab.in_cage for lab in labels], dtype=np.bool_),
            collision=np.array([lab.collision for lab in labels], dtype=np.bool_),
            labeller=np.array([LABELLER_CODES[lab.method] for lab in labels], dtype=np.uint8),
            tolerance=np.array([lab.tolerance for lab in labels], dtype=np.float32),
        )

    def subset(self, idx: int | slice | ArrayLike) -> LabelArrays:
        """The labels selected by ``idx`` (integer indices, a boolean mask or a slice)."""
        if not isinstance(idx, slice):
            idx = np.atleast_1d(np.asarray(idx))
        return LabelArrays(**{f.name: getattr(self, f.name)[idx] for f in fields(self)})

    @staticmethod
    def concat(parts: Sequence[LabelArrays]) -> LabelArrays:
        """The labels of ``parts`` one after the other."""
        if not parts:
            raise ValueError("LabelArrays.concat needs at least one part")
        names = [f.name for f in fields(LabelArrays)]
        return LabelArrays(**{n: np.concatenate([getattr(p, n) for p in parts]) for n in names})


_LABEL_DTYPES = {
    "q_cl": np.float32,
    "eps_col": np.float32,
    "in_cage": np.bool_,
    "collision": np.bool_,
    "labeller": np.uint8,
    "tolerance": np.float32,
}

LABEL_FIELDS: list[pa.Field] = [
    pa.field("q_cl", pa.float32(), nullable=False),
    pa.field("eps_col", pa.float32(), nullable=False),
    pa.field("in_cage", pa.bool_(), nullable=False),
    pa.field("collision", pa.bool_(), nullable=False),
    pa.field("labeller", pa.uint8(), nullable=False),
    pa.field("tolerance", pa.float32(), nullable=False),
]
"""Parquet columns holding a :class:`LabelArrays`, in file order."""


def sha256_bytes(data: bytes) -> str:
    """Hex sha256 of ``data``."""
    return hashlib.sha256(data).hexdigest()


def sha256_file(path: Path) -> str:
    """Hex sha256 of the file at ``path``, read in 1 MiB blocks."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically: a temporary file in the same folder, flushed and
    fsynced, then ``os.replace``d over ``path``. On any error the temporary file is removed and
    ``path`` is left as it was."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
    try:
        with open(tmp, "xb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    folder = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(folder)  # make the rename itself durable
    finally:
        os.close(folder)


def write_parquet(path: Path, table: pa.Table, file_kind: str, dictionary: Sequence[str]) -> str:
    """Write ``table`` atomically as a Parquet file tagged ``file_kind``; return its sha256.

    Fixed options make the bytes a function of the data alone: one row group, zstd level 9,
    dictionary encoding only for ``dictionary`` columns, byte-stream-split for float columns,
    page CRC32 checksums, no timestamps.
    """
    meta = {_FORMAT_KEY: file_kind.encode(), _VERSION_KEY: str(FORMAT_VERSION).encode()}
    table = table.replace_schema_metadata(meta)
    floats = [
        f.name for f in table.schema if pa.types.is_floating(f.type) and f.name not in dictionary
    ]
    sink = pa.BufferOutputStream()
    pq.write_table(
        table,
        sink,
        row_group_size=max(table.num_rows, 1),
        version="2.6",
        data_page_version="1.0",
        compression="zstd",
        compression_level=9,
        use_dictionary=list(dictionary),
        column_encoding=dict.fromkeys(floats, "BYTE_STREAM_SPLIT"),
        write_statistics=True,
        write_page_checksum=True,
    )
    data = sink.getvalue().to_pybytes()
    atomic_write_bytes(path, data)
    return sha256_bytes(data)


def read_parquet(
    path: Path, file_kind: str, schema: pa.Schema, sha256: str | None = None
) -> pa.Table:
    """Read a file written by :func:`write_parquet`, verifying it.

    Raises ``ValueError`` naming ``path`` when the sha256 differs from ``sha256`` (if given), the
    file is truncated or corrupted (unreadable Parquet, page CRC mismatch), is not a
    ``file_kind`` file of this format version, or its columns differ from ``schema``.
    """
    path = Path(path)
    data = path.read_bytes()
    if sha256 is not None and sha256_bytes(data) != sha256.lower():
        raise ValueError(
            f"{path}: sha256 mismatch (expected {sha256}, file has {sha256_bytes(data)}); "
            "the file is corrupted or was changed after the manifest was written"
        )
    try:
        # one file: ParquetFile reads it without pq.read_table's dataset layer (~0.15 s import)
        table = pq.ParquetFile(pa.BufferReader(data), page_checksum_verification=True).read()
    except (pa.ArrowException, OSError) as exc:
        raise ValueError(f"{path}: unreadable Parquet (truncated or corrupted?): {exc}") from exc
    meta = table.schema.metadata or {}
    if meta.get(_FORMAT_KEY) != file_kind.encode():
        found = meta.get(_FORMAT_KEY, b"none").decode(errors="replace")
        raise ValueError(f"{path}: not a cagelearn {file_kind} file (format tag {found!r})")
    version = meta.get(_VERSION_KEY, b"?").decode(errors="replace")
    if version != str(FORMAT_VERSION):
        raise ValueError(f"{path}: format version {version}, this reader needs {FORMAT_VERSION}")
    if not table.schema.remove_metadata().equals(schema):
        raise ValueError(f"{path}: columns differ from the {file_kind} schema:\n{table.schema}")
    return table


def label_columns(labels: LabelArrays) -> dict[str, pa.Array]:
    """The label columns of a table (see :data:`LABEL_FIELDS`)."""
    return {f.name: pa.array(getattr(labels, f.name), type=f.type) for f in LABEL_FIELDS}


def labels_from_table(table: pa.Table) -> LabelArrays:
    """The :class:`LabelArrays` held in the label columns of ``table``."""
    return LabelArrays(
        **{f.name: table.column(f.name).to_numpy(zero_copy_only=False) for f in LABEL_FIELDS}
    )
