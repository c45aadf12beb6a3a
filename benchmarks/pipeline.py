"""``python -m benchmarks.pipeline``: latency and throughput of CagePipeline (mask + clearance).

Scenes are configurations of one test object of the shipped PC-band dataset. The models come
from ``--mask`` / ``--clearance`` checkpoints, or are freshly initialised CageLitModules of the
default size (same cost as trained ones). ``--threshold`` defaults to a tiny value so that the
clearance network runs on every configuration: the worst case. Prints a Markdown table of
medians (timings on a shared machine are noisy).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from benchmarks.timing import median_seconds
from cagelearn.data.store import DatasetStore
from cagelearn.datasets import SHIPPED_DATASETS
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
    parser.add_argument("--threshold", type=float, default=1e-9)
    parser.add_argument("--batch", type=int, default=1000, help="configurations per batch")
    parser.add_argument("--singles", type=int, default=300, help="single-configuration calls")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    if args.mask and args.clearance:
        pipe = CagePipeline.from_checkpoints(args.mask, args.clearance, threshold=args.threshold)
    else:
        pipe = CagePipeline(
            CageLitModule(task="mask", arch=args.arch),
            CageLitModule(task="clearance", arch=args.arch),
            threshold=args.threshold,
        )
    obj, tools = scenes(max(args.batch, args.singles))

    for t in tools[:20]:  # warm up (numba compilation, torch kernels)
        pipe.evaluate(obj, t)
    latencies = []
    for t in tools[: args.singles]:
        t0 = time.perf_counter()
        pipe.evaluate(obj, t)
        latencies.append(time.perf_counter() - t0)
    ms = 1000 * np.array(latencies)
    batch = tools[: args.batch]
    t_batch = median_seconds(lambda: pipe.evaluate_batch(obj, batch), repeats=5)
    t_render = median_seconds(lambda: pipe.render(obj, batch), repeats=5)
    p_cage, _ = pipe.evaluate_batch(obj, batch)

    print(f"CagePipeline, {args.arch if not args.mask else 'checkpoints'}, "
          f"{args.threads} torch threads, threshold {args.threshold:g} "
          f"(clearance net on {np.mean(p_cage >= args.threshold):.0%} of configurations)\n")
    print("| measure | value | goal |")
    print("|---|---|---|")
    print(f"| single configuration, p50 | {np.median(ms):.2f} ms | <= 2 ms |")
    print(f"| single configuration, p95 | {np.quantile(ms, 0.95):.2f} ms | |")
    print(f"| batch of {len(batch)}, throughput | {len(batch) / t_batch:,.0f} configs/s "
          "| >= 5,000 configs/s |")
    print(f"| batch of {len(batch)}, rendering alone | {len(batch) / t_render:,.0f} configs/s | |")


if __name__ == "__main__":
    main()
