"""A dataset on disk: ``manifest.json``, the object table and the shards it lists.

The manifest is the single entry point: it names every file with its sha256, the generator's
parameters and the tool kinds that the shards' kind ids index. See docs/dataset_format.md.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

import numpy as np
from numpy.typing import NDArray

from cagelearn.data.objects import ObjectRecord, read_object_table
from cagelearn.data.schema import FORMAT_VERSION, atomic_write_bytes
from cagelearn.data.shards import Shard, ShardInfo, read_shard
from cagelearn.geometry import Disks
from cagelearn.tools import ToolKind

MANIFEST_FILE = "manifest.json"


@dataclass(frozen=True)
class Manifest:
    """What a dataset holds.

    Attributes:
        format_version: :data:`cagelearn.data.schema.FORMAT_VERSION` of the files.
        name: the dataset's name (e.g. ``"pc_band"``).
        params: the generator's parameters (JSON-serialisable), kept for provenance.
        tool_kinds: the tool kinds, as :func:`tool_kinds_to_json` writes them; a shard's kind id
            ``k`` means ``tool_kinds[k]``.
        objects_file, objects_sha256: the object table, relative to the dataset root.
        shards: the shards in dataset order.
    """

    format_version: int
    name: str
    params: dict
    tool_kinds: list[dict]
    objects_file: str
    objects_sha256: str
    shards: list[ShardInfo]


def tool_kinds_to_json(kinds: Sequence[ToolKind]) -> list[dict]:
    """``kinds`` as manifest entries: ``{"name", "n_disks", "diameter", "spacing"}`` each."""
    return [dataclasses.asdict(kind) for kind in kinds]


def tool_kinds_from_json(entries: Sequence[dict]) -> tuple[ToolKind, ...]:
    """The tool kinds of manifest entries (inverse of :func:`tool_kinds_to_json`)."""
    return tuple(ToolKind(**entry) for entry in entries)


def manifest_bytes(manifest: Manifest) -> bytes:
    """The manifest as stable JSON bytes: sorted keys, 2-space indent, ASCII, trailing newline."""
    data = dataclasses.asdict(manifest)
    try:
        text = json.dumps(data, sort_keys=True, indent=2, ensure_ascii=True, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"manifest is not JSON-serialisable: {exc}") from exc
    return (text + "\n").encode("ascii")


def write_manifest(root: Path, manifest: Manifest) -> None:
    """Write ``root / manifest.json`` atomically (see :func:`manifest_bytes`)."""
    for info in manifest.shards:
        _relative_file(info.file, "shard file")
    _relative_file(manifest.objects_file, "objects_file")
    atomic_write_bytes(Path(root) / MANIFEST_FILE, manifest_bytes(manifest))


def read_manifest(root: Path) -> Manifest:
    """Read and check ``root / manifest.json``; ``ValueError`` naming the file if malformed."""
    path = Path(root) / MANIFEST_FILE
    try:
        data = json.loads(path.read_text(encoding="ascii"))
        expected = {f.name for f in dataclasses.fields(Manifest)}
        if not isinstance(data, dict) or set(data) != expected:
            raise ValueError(f"keys must be {sorted(expected)}")
        if data["format_version"] != FORMAT_VERSION:
            raise ValueError(
                f"format_version {data['format_version']}, this reader needs {FORMAT_VERSION}"
            )
        tool_kinds_from_json(data["tool_kinds"])
        shards = [ShardInfo(**entry) for entry in data.pop("shards")]
        return Manifest(**data, shards=shards)
    except (ValueError, TypeError, KeyError) as exc:
        raise ValueError(f"{path}: invalid manifest: {exc}") from exc


def _relative_file(name: str, what: str) -> PurePosixPath:
    """``name`` as a path inside the dataset root (relative, no ``..``), else ``ValueError``."""
    path = PurePosixPath(name)
    if path.is_absolute() or ".." in path.parts or not path.parts:
        raise ValueError(f"{what} must be a path inside the dataset root, got {name!r}")
    return path


class DatasetStore:
    """A dataset opened for reading: manifest and object table checked, shards read on demand.

    Shards are verified (sha256, schema, object and tool-kind references) on their first
    :meth:`read` and cached.
    """

    def __init__(self, root: Path, manifest: Manifest, objects: list[ObjectRecord]) -> None:
        self.root = Path(root)
        self.manifest = manifest
        self.objects = objects
        self.tool_kinds = tool_kinds_from_json(manifest.tool_kinds)
        self._object_indices = np.array(sorted(rec.index for rec in objects), dtype=np.int64)
        self._cache: dict[int, Shard] = {}

    @classmethod
    def open(cls, root: Path) -> DatasetStore:
        """Open the dataset at ``root``: read the manifest, verify and read the object table,
        and check that every shard file exists."""
        root = Path(root)
        manifest = read_manifest(root)
        objects = read_object_table(
            root / _relative_file(manifest.objects_file, "objects_file"), manifest.objects_sha256
        )
        for info in manifest.shards:
            path = root / _relative_file(info.file, "shard file")
            if not path.is_file():
                raise FileNotFoundError(f"{path}: listed in {root / MANIFEST_FILE}, is missing")
        return cls(root, manifest, objects)

    def __len__(self) -> int:
        """Total number of configurations over all shards."""
        return sum(info.n_rows for info in self.manifest.shards)

    @property
    def n_shards(self) -> int:
        return len(self.manifest.shards)

    def object_disks(self) -> dict[int, Disks]:
        """Disks ``(k, 3)`` of every object, keyed by object index."""
        return {rec.index: rec.disks for rec in self.objects}

    def read(self, shard_idx: int) -> Shard:
        """Shard ``shard_idx`` of the manifest, verified on first read, then cached."""
        if not 0 <= shard_idx < self.n_shards:
            raise ValueError(f"shard_idx must lie in [0, {self.n_shards}), got {shard_idx}")
        if shard_idx not in self._cache:
            info = self.manifest.shards[shard_idx]
            path = self.root / _relative_file(info.file, "shard file")
            shard = read_shard(path, info.sha256)
            self._check_references(path, info, shard)
            self._cache[shard_idx] = shard
        return self._cache[shard_idx]

    def load_all(self) -> Shard:
        """All shards concatenated in manifest order."""
        return Shard.concat([self.read(k) for k in range(self.n_shards)])

    def sampled_rows(self, object_index: NDArray[np.integer]) -> NDArray[np.bool_]:
        """``(n,)`` bool over the rows of :meth:`load_all` (their ``object_index``): the ones the
        sampler drew. All of them, unless the dataset was made with ``boundary_children``: then
        each training object's near-boundary moves follow its ``configs_per_object`` sampled
        rows (``data_gen.jobs``) and are False here."""
        if not self.manifest.params.get("boundary_children"):
            return np.ones(object_index.shape[0], dtype=bool)
        per_object = int(self.manifest.params["configs_per_object"])
        starts = np.flatnonzero(np.r_[True, object_index[1:] != object_index[:-1]])
        lengths = np.diff(np.r_[starts, object_index.shape[0]])
        return np.arange(object_index.shape[0]) - np.repeat(starts, lengths) < per_object

    def _check_references(self, path: Path, info: ShardInfo, shard: Shard) -> None:
        if len(shard) != info.n_rows:
            raise ValueError(f"{path}: {len(shard)} rows, the manifest says {info.n_rows}")
        unknown = np.setdiff1d(shard.object_index, self._object_indices)
        if unknown.size:
            raise ValueError(f"{path}: object indices {unknown[:5].tolist()} not in object table")
        ids = shard.configs.kind_ids
        if ids.size and (ids.min() < -1 or ids.max() >= len(self.tool_kinds)):
            raise ValueError(
                f"{path}: tool kind ids in [{ids.min()}, {ids.max()}], "
                f"expected -1 (no tool) or [0, {len(self.tool_kinds)})"
            )
