"""``python -m benchmarks.fit``: end-to-end training throughput and loader starvation in a real fit.

Runs ``python train.py`` (shipped PC-band, mask task, multires) for one epoch of ``--batches``
training batches per variant (torch threads x DataLoader workers), and reads the
``perf/train_samples_per_s`` and ``perf/data_wait_fraction`` that the ``TrainingThroughput``
callback writes to ``metrics.json``. Rounds interleave the variants so that a change in machine
load hits all of them alike; the table gives medians over rounds. Runs go under
``outputs/bench/fit/``.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from cagelearn.datasets import REPO_ROOT

OUT = REPO_ROOT / "outputs" / "bench" / "fit"


def run_fit(threads: int, workers: int, batches: int, run_dir: Path) -> dict[str, float]:
    """``perf/...`` figures of one ``train.py`` fit with these settings."""
    overrides = [
        f"num_threads={threads}",
        f"data.num_workers={workers}",
        "trainer.max_epochs=1",
        f"trainer.limit_train_batches={batches}",
        "+trainer.limit_val_batches=2",
        "test=false",
        "callbacks.rich_progress_bar=null",
        f"hydra.run.dir={run_dir}",
    ]
    subprocess.run(
        [sys.executable, str(REPO_ROOT / "train.py"), *overrides],
        check=True,
        cwd=REPO_ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    metrics = json.loads((run_dir / "metrics.json").read_text())
    return {k: v for k, v in metrics.items() if k.startswith("perf/")}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--workers", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--batches", type=int, default=150, help="training batches of 100")
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()

    variants = list(itertools.product(args.threads, args.workers))
    results: dict[tuple[int, int], list[dict[str, float]]] = {v: [] for v in variants}
    loads = []
    for round_index in range(args.rounds):
        loads.append(os.getloadavg()[0])
        for threads, workers in variants:
            run_dir = OUT / f"round{round_index}_threads{threads}_workers{workers}"
            results[threads, workers].append(run_fit(threads, workers, args.batches, run_dir))
            print(f"round {round_index}: threads={threads} workers={workers} "
                  f"{results[threads, workers][-1]}", file=sys.stderr)

    print(f"Real fits of {args.batches} batches of 100 (shipped PC-band, mask, multires); "
          f"medians of {args.rounds} rounds; load average before rounds: "
          + ", ".join(f"{x:.2f}" for x in loads) + "\n")
    print("| torch threads | loader workers | samples/s end to end | time waiting for data |")
    print("|---|---|---|---|")
    for threads, workers in variants:
        runs = results[threads, workers]
        speed = np.median([r["perf/train_samples_per_s"] for r in runs])
        wait = np.median([r["perf/data_wait_fraction"] for r in runs])
        print(f"| {threads} | {workers} | {speed:,.0f} | {wait:.1%} |")


if __name__ == "__main__":
    main()
