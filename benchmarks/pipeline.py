"""``python -m benchmarks.pipeline``: latency and throughput of CagePipeline (mask + clearance).

Scenes are configurations of one test object of the shipped PC-band dataset. The models come
from ``--mask`` / ``--clearance`` checkpoints, or are freshly initialised CageLitModules of the
default size (same cost as trained ones). The latencies and the first throughput are measured at
a tiny threshold, so that the clearance network runs on every configuration: the worst case. A
second throughput uses ``--threshold`` (0.5): the clearance network then runs only where the
mask network says caged (meaningful with trained checkpoints). The networks and the renderer are
also timed alone. Prints a Markdown table of medians (timings on a shared machine are noisy).
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from cagelearn.data.store import DatasetStore
from cagelearn.datasets import SHIPPED_DATASETS
from cagelearn.evaluation.timing import time_pipeline
from cagelearn.models.lit import CageLitModule
from cagelearn.pipeline import CagePipeline
from cagelearn.tools import tools_to_disks


def scenes(n: int) -> tuple[np.ndarray, list[np.ndarray]]:
    """Object disks ``(N, 3)`` and ``n`` tool-disk arrays of one shipped PC-band test object."""
    store = DatasetStore.open(SHIPPED_DATASETS["pc_band"])
    shard = store.load_all()
    obj = next(rec for rec in store.objects if rec.split == "test")
    rows = np.flatnonzero(shard.object_index == obj.index)[:n]
    configs = shard.configs
    tools = [tools_to_disks(store.tool_kinds, configs.kind_ids[r], configs.poses[r]) for r in rows]
    return obj.disks, tools


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mask", help="mask-task checkpoint (default: fresh model)")
    parser.add_argument("--clearance", help="clearance-task checkpoint (default: fresh model)")
    parser.add_argument("--arch", default="multires", help="architecture of fresh models")
    parser.add_argument("--threads", type=int, default=2, help="torch intra-op threads")
    parser.add_argument("--threshold", type=float, default=0.5, help="for the typical-case row")
    parser.add_argument("--batch", type=int, default=1000, help="configurations per batch")
    parser.add_argument("--singles", type=int, default=300, help="single-configuration calls")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    if args.mask and args.clearance:
        pipe = CagePipeline.from_checkpoints(args.mask, args.clearance, threshold=args.threshold)
        source = "checkpoints"
    else:
        pipe = CagePipeline(
            CageLitModule(task="mask", arch=args.arch),
            CageLitModule(task="clearance", arch=args.arch),
            threshold=args.threshold,
        )
        source = f"fresh {args.arch} models"
    obj, tools = scenes(max(args.batch, args.singles))
    t = time_pipeline(pipe, obj, tools[: args.batch], singles=args.singles)

    n = t.batch
    print(f"CagePipeline, {source}, {args.threads} torch threads, both networks on every "
          "configuration (worst case); medians\n")
    print("| measure | value | goal |")
    print("|---|---|---|")
    print(f"| single configuration, p50 | {t.single_ms(0.5):.2f} ms | <= 2 ms |")
    print(f"| single configuration, p95 | {t.single_ms(0.95):.2f} ms | |")
    print(f"| batch of {n}: evaluate_batch (chunks of {t.chunk_size}) | {t.rate(t.batch_s):,.0f} "
          "configs/s | >= 5,000 configs/s |")
    print(f"| batch of {n}: evaluate_batch in one chunk (baseline) | {t.rate(t.one_chunk_s):,.0f} "
          "configs/s | |")
    print(f"| batch of {n}: evaluate_batch at threshold {args.threshold:g} (clearance network on "
          f"{t.typical_caged:.0%}) | {t.rate(t.typical_s):,.0f} configs/s | |")
    print(f"| batch of {n}: mask network alone | {t.rate(t.mask_s):,.0f} configs/s | |")
    print(f"| batch of {n}: clearance network alone | {t.rate(t.clearance_s):,.0f} configs/s | |")
    print(f"| batch of {n}: rendering alone | {t.rate(t.render_s):,.0f} configs/s | |")


if __name__ == "__main__":
    main()
