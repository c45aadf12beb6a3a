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


WORST_CASE_THRESHOLD = 1e-9
"""Every configuration counts as caged: the clearance network always runs."""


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
        pipe = CagePipeline.from_checkpoints(
            args.mask, args.clearance, threshold=WORST_CASE_THRESHOLD
        )
        source = "checkpoints"
    else:
        pipe = CagePipeline(
            CageLitModule(task="mask", arch=args.arch),
            CageLitModule(task="clearance", arch=args.arch),
            threshold=WORST_CASE_THRESHOLD,
        )
        source = f"fresh {args.arch} models"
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
    images = torch.from_numpy(pipe.render(obj, batch))
    with torch.inference_mode():
        t_mask = median_seconds(lambda: pipe.mask_model(images), repeats=5)
        t_clearance = median_seconds(lambda: pipe.clearance_model(images), repeats=5)
    t_render = median_seconds(lambda: pipe.render(obj, batch), repeats=5)
    t_batch = median_seconds(lambda: pipe.evaluate_batch(obj, batch), repeats=5)
    typical = CagePipeline(pipe.mask_model, pipe.clearance_model, threshold=args.threshold)
    t_typical = median_seconds(lambda: typical.evaluate_batch(obj, batch), repeats=5)
    caged = float(np.mean(typical.evaluate_batch(obj, batch)[0] >= args.threshold))

    n = len(batch)
    print(f"CagePipeline, {source}, {args.threads} torch threads, both networks on every "
          "configuration (worst case); medians\n")
    print("| measure | value | goal |")
    print("|---|---|---|")
    print(f"| single configuration, p50 | {np.median(ms):.2f} ms | <= 2 ms |")
    print(f"| single configuration, p95 | {np.quantile(ms, 0.95):.2f} ms | |")
    print(f"| batch of {n}: evaluate_batch | {n / t_batch:,.0f} configs/s | >= 5,000 configs/s |")
    print(f"| batch of {n}: evaluate_batch at threshold {args.threshold:g} (clearance network on "
          f"{caged:.0%}) | {n / t_typical:,.0f} configs/s | |")
    print(f"| batch of {n}: mask network alone | {n / t_mask:,.0f} configs/s | |")
    print(f"| batch of {n}: clearance network alone | {n / t_clearance:,.0f} configs/s | |")
    print(f"| batch of {n}: rendering alone | {n / t_render:,.0f} configs/s | |")


if __name__ == "__main__":
    main()
