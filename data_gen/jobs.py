"""One unit of resumable work: one object, its disk approximation and its labelled configurations.

A finished job leaves three files in ``<out_dir>/parts/``: the object's one-row object table, its
configuration shard, and a ``.done`` JSON with both files' sha256, written last and atomically.
A job counts as done only if its ``.done`` file exists and both checksums match.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cagelearn.caging import label_batch
from cagelearn.data.objects import ObjectRecord, read_object_table, write_object_table
from cagelearn.data.schema import LabelArrays, atomic_write_bytes
from cagelearn.data.shards import Shard, read_shard, sha256_file, write_shard
from cagelearn.disks import approximate_by_disks
from cagelearn.moves import near_boundary
from cagelearn.sampling import Configurations, sample_configurations
from cagelearn.shapes import ShapeRecord
from data_gen.params import GenerationParams

PARTS_DIR = "parts"
BOUNDARY_STREAM = 1
"""Third seed word of the near-boundary moves' random stream (``[seed, object index, 1]``): the
sampled configurations do not change with them."""


@dataclass(frozen=True)
class ObjectJob:
    """Label ``params.configs_per_object`` configurations around object ``index``."""

    index: int
    shape: ShapeRecord
    split: str
    params: GenerationParams

    @property
    def stem(self) -> Path:
        return self.params.out_dir / PARTS_DIR / f"object-{self.index:06d}"

    @property
    def objects_path(self) -> Path:
        return self.stem.with_suffix(".objects.parquet")

    @property
    def shard_path(self) -> Path:
        return self.stem.with_suffix(".configs.parquet")

    @property
    def done_path(self) -> Path:
        return self.stem.with_suffix(".done")


def job_is_done(job: ObjectJob) -> bool:
    """Whether ``job`` finished earlier and its files are intact."""
    try:
        done = json.loads(job.done_path.read_text())
        return (
            sha256_file(job.objects_path) == done["objects_sha256"]
            and sha256_file(job.shard_path) == done["shard_sha256"]
        )
    except (OSError, ValueError, KeyError):
        return False


def run_job(job: ObjectJob) -> int:
    """Do ``job`` and write its files atomically; returns the number of sampled configurations
    (the progress unit: near-boundary configurations come on top)."""
    p = job.params
    approx = approximate_by_disks(job.shape.polygon, max_disks=p.max_disks)
    record = ObjectRecord(
        index=job.index,
        id=job.shape.id,
        family=job.shape.family,
        source=job.shape.source,
        split=job.split,
        a_e=float(approx.a_e),
        disks=approx.disks,
    )
    rng = np.random.default_rng([p.seed, job.index])
    configs = sample_configurations(
        approx.disks,
        p.configs_per_object,
        mode=p.mode,
        kinds=p.tool_kinds,
        rng=rng,
        a_e=record.a_e,
        n_tools=p.n_tools,
        gamma=p.gamma,
    )
    options = dict(p.labeller_options)
    if p.method == "rrt":
        options.setdefault("seed", p.seed * 1_000_003 + job.index)

    def labelled(batch: Configurations) -> LabelArrays:
        tools = batch.all_tool_disks(p.tool_kinds)
        return LabelArrays.from_labels(label_batch(approx.disks, tools, method=p.method,
                                                   **options))

    labels = labelled(configs)
    if p.boundary_children and job.split == "train" and labels.in_cage.any():
        children = near_boundary(
            approx.disks, configs.subset(labels.in_cage), p.tool_kinds, p.boundary_children,
            np.random.default_rng([p.seed, job.index, BOUNDARY_STREAM]), p.boundary_shift,
            p.boundary_turn)
        configs = Configurations.concat([configs, children])
        labels = LabelArrays.concat([labels, labelled(children)])
    shard = Shard(
        object_index=np.full(len(configs), job.index, dtype=np.int32),
        configs=configs,
        labels=labels,
    )
    job.stem.parent.mkdir(parents=True, exist_ok=True)
    objects_sha = write_object_table(job.objects_path, [record])
    shard_sha = write_shard(job.shard_path, shard)
    done = {"objects_sha256": objects_sha, "shard_sha256": shard_sha, "n_rows": len(configs)}
    atomic_write_bytes(job.done_path, json.dumps(done, sort_keys=True).encode())
    return p.configs_per_object


def read_job(job: ObjectJob) -> tuple[ObjectRecord, Shard]:
    """The verified outputs of a finished job."""
    done = json.loads(job.done_path.read_text())
    (record,) = read_object_table(job.objects_path, done["objects_sha256"])
    return record, read_shard(job.shard_path, done["shard_sha256"])
