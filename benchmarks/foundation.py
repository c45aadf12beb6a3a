"""``python -m benchmarks.foundation``: shapes/s, disk approximation, renders/s, bytes/config.

Medians of repeated runs on this machine; the numbers are printed as a Markdown table.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from cagelearn.data.schema import LabelArrays
from cagelearn.data.shards import Shard, write_shard
from cagelearn.disks import approximate_by_disks
from cagelearn.evaluation.timing import median_seconds
from cagelearn.render import render_disks_batch
from cagelearn.sampling import sample_configurations
from cagelearn.shapes import generate_library
from cagelearn.tools import default_tool_kinds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n-shapes", type=int, default=1000)
    parser.add_argument("--n-scenes", type=int, default=20000)
    args = parser.parse_args()
    rows: list[tuple[str, str]] = []

    t_shapes = median_seconds(lambda: generate_library(args.n_shapes, 0), repeats=3)
    rows.append(("shape generation", f"{args.n_shapes / t_shapes:,.0f} shapes/s"))

    shapes = generate_library(args.n_shapes, 0)
    t0 = time.perf_counter()
    approx = [approximate_by_disks(s.polygon) for s in shapes]
    t_disk = (time.perf_counter() - t0) / len(shapes)
    a_e = np.array([a.a_e for a in approx])
    rows.append(("disk approximation (N=100)", f"{1000 * t_disk:.1f} ms/object"))
    rows.append(("a_e median / p90", f"{np.median(a_e):.4f} / {np.quantile(a_e, 0.9):.4f}"))

    kinds = default_tool_kinds()
    configs = sample_configurations(approx[0].disks, args.n_scenes, mode="band", kinds=kinds,
                                    rng=np.random.default_rng(0), a_e=approx[0].a_e)
    tools = [configs.tool_disks(i, kinds) for i in range(len(configs))]
    m = max(len(t) for t in tools)
    padded = np.zeros((len(tools), m, 3))
    counts = np.array([len(t) for t in tools])
    for i, t in enumerate(tools):
        padded[i, : len(t)] = t
    t_render = median_seconds(lambda: render_disks_batch(padded, counts), repeats=5)
    rows.append(("rendering, tool channel 64x64", f"{len(tools) / t_render:,.0f} scenes/s"))

    t_sample = median_seconds(
        lambda: sample_configurations(approx[0].disks, 5000, mode="band", kinds=kinds,
                                      rng=np.random.default_rng(1), a_e=approx[0].a_e),
        repeats=3,
    )
    rows.append(("PC-band sampling", f"{5000 / t_sample:,.0f} configs/s"))

    n = len(configs)
    rng = np.random.default_rng(0)
    labels = LabelArrays(
        q_cl=rng.uniform(0, 10, n).astype(np.float32),
        eps_col=rng.uniform(0, 10, n).astype(np.float32),
        in_cage=rng.random(n) < 0.05,
        collision=np.zeros(n, dtype=bool),
        labeller=np.ones(n, dtype=np.uint8),
        tolerance=np.full(n, 0.5, dtype=np.float32),
    )
    shard = Shard(object_index=np.repeat(np.arange(n // 200, dtype=np.int32), 200)[:n],
                  configs=configs, labels=labels)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "shard.parquet"
        write_shard(path, shard)
        rows.append(("bytes per configuration", f"{path.stat().st_size / n:.1f} B"))

    print("| measure | value |\n|---|---|")
    for name, value in rows:
        print(f"| {name} | {value} |")


if __name__ == "__main__":
    main()
