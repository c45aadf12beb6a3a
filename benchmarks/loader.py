"""``python -m benchmarks.loader``: samples/s of ``CageDataModule``'s training loader.

For each worker count: the median over ``--repeats`` passes of ``--batches`` batches (after
``--warmup`` untimed batches of each pass, so worker start-up and prefetch are left out), plus the
time to the first batch of a fresh loader. The model's training step targets >= 2,000 samples/s.
"""

from __future__ import annotations

import argparse
import itertools
import time

import numpy as np

from cagelearn.data.datamodule import TASKS, CageDataModule
from cagelearn.datasets import SHIPPED_DATASETS


def samples_per_second(
    dm: CageDataModule, batches: int, warmup: int, repeats: int
) -> tuple[float, float]:
    """(median samples/s over ``repeats`` passes, seconds to the first batch of a fresh loader)."""
    loader = dm.train_dataloader()
    t0 = time.perf_counter()
    iterator = iter(loader)
    next(iterator)
    first = time.perf_counter() - t0
    rates = []
    for _ in range(repeats):
        batch_iter = iter(loader)
        for _ in itertools.islice(batch_iter, warmup):
            pass
        t0 = time.perf_counter()
        n = sum(images.shape[0] for images, _ in itertools.islice(batch_iter, batches))
        rates.append(n / (time.perf_counter() - t0))
    return float(np.median(rates)), first


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--root", default=str(SHIPPED_DATASETS["pc_band"]))
    parser.add_argument("--task", default="mask", choices=TASKS)
    parser.add_argument("--batch-size", type=int, default=100)
    parser.add_argument("--workers", type=int, nargs="+", default=[0, 2])
    parser.add_argument("--batches", type=int, default=100, help="timed batches per pass")
    parser.add_argument("--warmup", type=int, default=5, help="untimed batches per pass")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    print(f"root {args.root}, task {args.task}, batch {args.batch_size}")
    print("| num_workers | setup s | first batch s | samples/s (median) |\n|---|---|---|---|")
    for workers in args.workers:
        t0 = time.perf_counter()
        dm = CageDataModule(
            args.root, task=args.task, batch_size=args.batch_size, num_workers=workers
        )
        dm.setup()
        setup_s = time.perf_counter() - t0
        rate, first = samples_per_second(dm, args.batches, args.warmup, args.repeats)
        print(f"| {workers} | {setup_s:.2f} | {first:.2f} | {rate:,.0f} |")


if __name__ == "__main__":
    main()
