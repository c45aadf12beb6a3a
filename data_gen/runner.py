"""Plan, run (resumably, on a pool or a Ray cluster) and merge a dataset-generation job."""

from __future__ import annotations

import json
import shutil
import warnings
from collections.abc import Callable, Iterable

import numpy as np
from tqdm import tqdm

from cagelearn.data.objects import write_object_table
from cagelearn.data.schema import FORMAT_VERSION, atomic_write_bytes
from cagelearn.data.shards import Shard, ShardInfo, write_shard
from cagelearn.data.store import (
    MANIFEST_FILE,
    DatasetStore,
    Manifest,
    tool_kinds_to_json,
    write_manifest,
)
from cagelearn.shapes import generate_library
from data_gen.backends import run_jobs
from data_gen.jobs import PARTS_DIR, ObjectJob, job_is_done, read_job
from data_gen.params import GenerationParams

PARAMS_FILE = "params.json"

BYTES_PER_CONFIG: int = 64
"""Disk use of one labelled configuration in a part or a merged shard, rounded up (the cpu
preset's 1.5 M configurations take 68 MB merged, 45 B each)."""

DISK_MARGIN: int = 256 * 2**20
"""Free space kept beyond the estimate (bytes)."""
_SPLIT_STREAM = 0x5B117  # a fixed stream id: the split is independent of the sampling streams


def split_objects(n_objects: int, fractions: tuple[float, float, float], seed: int) -> list[str]:
    """Seeded train/val/test assignment of object indices ``0..n_objects-1``.

    Prefix-stable: indices go in blocks of the smallest size ``b`` <= 100 in which the fractions
    are whole counts (10 for 0.8/0.1/0.1), each block a seeded shuffle of those counts. Object
    ``i``'s split so depends on ``(seed, i, fractions)`` alone: a smaller dataset of the same seed
    (the shipped one) puts each object where a larger one (the cpu or paper preset) does, and
    networks trained on a preset never see the shipped data's val and test objects.
    """
    block = _block_size(fractions)
    n_val, n_test = round(fractions[1] * block), round(fractions[2] * block)
    pattern = np.array(["val"] * n_val + ["test"] * n_test + ["train"] * (block - n_val - n_test))
    names: list[str] = []
    for k in range(-(-n_objects // block)):
        order = np.random.default_rng([seed, _SPLIT_STREAM, k]).permutation(block)
        names.extend(str(s) for s in pattern[order])
    return names[:n_objects]


def _block_size(fractions: tuple[float, float, float], largest: int = 100) -> int:
    """Smallest block size in which every fraction is a whole count (``largest`` if none)."""
    for size in range(1, largest + 1):
        if all(abs(f * size - round(f * size)) < 1e-9 for f in fractions):
            return size
    return largest


def plan_jobs(params: GenerationParams) -> list[ObjectJob]:
    """One job per object, in index order."""
    mix = params.shape_mix()
    shapes = generate_library(params.n_objects, params.seed, mix)
    if mix.skipped:
        counts = ", ".join(f"{n} {why}" for why, n in sorted(mix.skipped.items()))
        warnings.warn(f"skipped {mix.skipped.total()} mesh draws ({counts}); redrawn", stacklevel=2)
    splits = split_objects(params.n_objects, params.split, params.seed)
    return [
        ObjectJob(index=i, shape=s, split=splits[i], params=params)
        for i, s in enumerate(shapes)
    ]


def check_or_record_params(params: GenerationParams) -> None:
    """Refuse to resume into an ``out_dir`` made with other content parameters."""
    path = params.out_dir / PARAMS_FILE
    wanted = json.dumps(params.content_dict(), sort_keys=True, indent=1)
    if path.exists():
        if path.read_text() != wanted:
            raise ValueError(
                f"bad parameter out_dir={str(params.out_dir)!r}: it holds a dataset made with "
                f"other parameters (see {path}); use another out_dir or delete it"
            )
        return
    atomic_write_bytes(path, wanted.encode())


ProgressFn = Callable[[Iterable[int], int, int], Iterable[int]]


def generate(params: GenerationParams, progress: ProgressFn | None = None) -> Manifest:
    """Make the dataset described by ``params`` in ``params.out_dir``; resumes unfinished work.

    Returns the manifest of the finished dataset. ``progress`` wraps the stream of finished
    job sizes (default: a tqdm bar in configurations/s with ETA).
    """
    params.out_dir.mkdir(parents=True, exist_ok=True)
    check_or_record_params(params)
    manifest_path = params.out_dir / MANIFEST_FILE
    if manifest_path.exists():
        return DatasetStore.open(params.out_dir).manifest
    jobs = plan_jobs(params)
    pending = [j for j in jobs if not job_is_done(j)]
    total = params.n_objects * params.configs_per_object
    already = (len(jobs) - len(pending)) * params.configs_per_object
    check_disk_space(params, total - already, total)
    finished = run_jobs(pending, params)
    for _ in (progress or _tqdm_progress)(finished, total, already):
        pass
    return merge(params, jobs)


class DiskSpaceError(OSError):
    """Too little free space for the generation asked for."""


def check_disk_space(params: GenerationParams, pending_configs: int, total_configs: int) -> None:
    """Refuse to start when ``params.out_dir``'s disk cannot hold the parts still to write and the
    merged shards (both exist at once while merging), plus :data:`DISK_MARGIN`."""
    needed = (pending_configs + total_configs) * BYTES_PER_CONFIG + DISK_MARGIN
    free = shutil.disk_usage(params.out_dir).free
    if free < needed:
        raise DiskSpaceError(
            f"not enough disk space at out_dir={str(params.out_dir)!r}: {params.name} needs about "
            f"{needed / 2**30:.2f} GiB ({pending_configs:,} configurations still to label, "
            f"{total_configs:,} to merge) but {free / 2**30:.2f} GiB are free; free some space "
            f"or choose another out_dir"
        )


def _tqdm_progress(sizes: Iterable[int], total: int, already: int) -> Iterable[int]:
    bar = tqdm(total=total, initial=already, unit="cfg", unit_scale=total >= 10_000,
               dynamic_ncols=True,
               desc="labelling", smoothing=0.1)
    with bar:
        for n in sizes:
            bar.update(n)
            yield n


def merge(params: GenerationParams, jobs: list[ObjectJob]) -> Manifest:
    """Merge finished parts into the final object table, shards and manifest; drop the parts."""
    records, shards = zip(*(read_job(j) for j in jobs), strict=True)
    root = params.out_dir
    objects_sha = write_object_table(root / "objects.parquet", list(records))
    merged = Shard.concat(shards)
    (root / "shards").mkdir(exist_ok=True)
    infos = []
    n = len(merged.object_index)
    for k, start in enumerate(range(0, n, params.configs_per_shard)):
        idx = np.arange(start, min(n, start + params.configs_per_shard))
        part = merged.subset(idx)
        rel = f"shards/shard-{k:05d}.parquet"
        sha = write_shard(root / rel, part)
        infos.append(ShardInfo(file=rel, n_rows=len(idx), sha256=sha))
    manifest = Manifest(
        format_version=FORMAT_VERSION,
        name=params.name,
        params=params.content_dict(),
        tool_kinds=tool_kinds_to_json(params.tool_kinds),
        objects_file="objects.parquet",
        objects_sha256=objects_sha,
        shards=infos,
    )
    write_manifest(root, manifest)
    shutil.rmtree(root / PARTS_DIR, ignore_errors=True)
    return manifest
