"""``python -m benchmarks.train_step``: training-step throughput of the caging nets on the CPU.

One training step = forward + loss + backward + Adam step of ``CageLitModule`` (task "mask",
loss "mse") on a fixed synthetic batch (default 100, the paper's batch size), no data loading.
Variants around the default (multires, width 8, BatchNorm in the Inception blocks, channels-last,
2 threads, fused Adam): threads, memory format, BatchNorm, ``torch.compile``, for-loop Adam,
widths, single-res, and the same step driven by a real ``lightning.Trainer`` (adds hooks and
logging). ``--threads N`` runs every variant with N threads (1 gives comparable numbers on a
machine whose cores are busy with other processes, where 2 threads wait on each other).

Rounds interleave the variants so that a change in machine load hits all of them alike; the
table gives the median samples/s over rounds (each round: the median step of ``--steps``
steps) and the load average (1 min) seen before each round. On a shared machine, read only
the medians and the load next to them.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import lightning as L
import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset

from cagelearn.models import CageLitModule, build_net, count_parameters


@dataclass(frozen=True)
class Variant:
    """One benchmarked configuration."""

    name: str
    arch: str = "multires"
    width: int = 8
    norm: bool = True
    channels_last: bool = True
    threads: int = 2
    compile: bool = False
    fused_adam: bool = True
    trainer: bool = False


DEFAULT = Variant("default")
VARIANTS = (
    DEFAULT,
    replace(DEFAULT, name="threads=1", threads=1),
    replace(DEFAULT, name="NCHW (no channels_last)", channels_last=False),
    replace(DEFAULT, name="no BatchNorm", norm=False),
    replace(DEFAULT, name="torch.compile", compile=True),
    replace(DEFAULT, name="for-loop Adam (not fused)", fused_adam=False),
    replace(DEFAULT, name="width=4", width=4),
    replace(DEFAULT, name="width=6", width=6),
    replace(DEFAULT, name="width=12", width=12),
    replace(DEFAULT, name="width=16", width=16),
    replace(DEFAULT, name="singleres", arch="singleres"),
    replace(DEFAULT, name="lightning.Trainer", trainer=True),
)


def synthetic_batch(batch: int, seed: int = 0) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """Random images ``(batch, 2, 64, 64)`` in [0, 1] and random 0/1 ``in_cage`` labels."""
    g = torch.Generator().manual_seed(seed)
    images = torch.rand(batch, 2, 64, 64, generator=g)
    labels = (torch.rand(batch, generator=g) < 0.5).float()
    return images, {"in_cage": labels, "q_cl": labels}


def make_module(v: Variant) -> CageLitModule:
    """The LightningModule of variant ``v`` (the net rebuilt without BatchNorm if asked)."""
    module = CageLitModule(arch=v.arch, width=v.width, channels_last=v.channels_last,
                           compile=v.compile)
    if not v.norm:
        module.net = build_net(v.arch, width=v.width, norm=False)
        if v.channels_last:
            module.net.to(memory_format=torch.channels_last)
    return module


class _StepTimer(L.Callback):
    """Records the time at the end of every training batch."""

    def __init__(self) -> None:
        self.ends: list[float] = []

    def on_train_batch_end(self, *args: object) -> None:
        self.ends.append(time.perf_counter())


class _Repeat(Dataset):
    def __init__(self, batch: object, n: int) -> None:
        self.batch, self.n = batch, n

    def __len__(self) -> int:
        return self.n

    def __getitem__(self, i: int) -> object:
        return self.batch


class StepRunner:
    """Variant ``v`` built once (module, optimizer, batch), then timed in rounds."""

    def __init__(self, v: Variant, batch_size: int, warmup: int) -> None:
        torch.set_num_threads(v.threads)
        self.variant, self.warmup = v, warmup
        self.module = make_module(v)
        self.batch = synthetic_batch(batch_size)
        if v.fused_adam:
            self.optimizer = self.module.configure_optimizers()
        else:
            self.optimizer = torch.optim.Adam(self.module.parameters(), lr=1e-3)
        if not v.trainer:
            for _ in range(warmup + (2 if v.compile else 0)):  # compile: tracing and codegen
                self.step()

    def step(self) -> None:
        loss, _ = self.module.compute_loss(self.batch)
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        self.optimizer.step()

    def seconds(self, steps: int) -> list[float]:
        """Wall times of ``steps`` training steps."""
        torch.set_num_threads(self.variant.threads)
        if self.variant.trainer:
            return self._trainer_seconds(steps)
        times = []
        for _ in range(steps):
            t0 = time.perf_counter()
            self.step()
            times.append(time.perf_counter() - t0)
        return times

    def _trainer_seconds(self, steps: int) -> list[float]:
        timer = _StepTimer()
        n = self.warmup + steps
        trainer = L.Trainer(max_steps=n, accelerator="cpu", logger=False,
                            enable_checkpointing=False, enable_progress_bar=False,
                            enable_model_summary=False, callbacks=[timer])
        trainer.fit(self.module, train_dataloaders=DataLoader(_Repeat(self.batch, n),
                                                              batch_size=None))
        return np.diff(timer.ends[self.warmup - 1 :]).tolist()


def run(variants: tuple[Variant, ...], rounds: int, steps: int, warmup: int,
        batch_size: int) -> tuple[list[dict], list[float]]:
    """Rows (variant, params, median samples/s over rounds and range) and the loads seen."""
    runners = [StepRunner(v, batch_size, warmup) for v in variants]
    rates: list[list[float]] = [[] for _ in variants]
    loads = []
    for _ in range(rounds):
        loads.append(os.getloadavg()[0])
        for runner, out in zip(runners, rates, strict=True):
            out.append(batch_size / float(np.median(runner.seconds(steps))))
    rows = []
    for runner, r in zip(runners, np.asarray(rates), strict=True):
        rows.append({**asdict(runner.variant), "params": count_parameters(runner.module.net),
                     "samples_per_s": float(np.median(r)), "min": float(r.min()),
                     "max": float(r.max())})
    return rows, loads


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--warmup", type=int, default=3)
    parser.add_argument("--batch", type=int, default=100)
    parser.add_argument("--only", nargs="*", help="variant names to run (default: all)")
    parser.add_argument("--threads", type=int,
                        help="run every variant with this many threads (drops 'threads=1')")
    parser.add_argument("--json", type=Path, help="also write the rows as JSON here")
    args = parser.parse_args()
    variants = tuple(v for v in VARIANTS if not args.only or v.name in args.only)
    if args.threads:
        variants = tuple(replace(v, threads=args.threads) for v in variants
                         if v.name != "threads=1")
    rows, loads = run(variants, args.rounds, args.steps, args.warmup, args.batch)
    print(f"batch {args.batch}, {args.rounds} rounds x {args.steps} steps, "
          f"threads {args.threads or 'per variant'}, torch "
          f"{torch.__version__}, {os.cpu_count()} CPUs, load (1 min) before each round: "
          + ", ".join(f"{x:.2f}" for x in loads))
    print(f"| {'variant':26s} | params  | samples/s (median) | range       |")
    print(f"|{'-' * 28}|---------|--------------------|-------------|")
    for row in rows:
        print(f"| {row['name']:26s} | {row['params']:7d} | {row['samples_per_s']:18.0f} | "
              f"{row['min']:5.0f}-{row['max']:<5.0f} |")
    if args.json:
        args.json.write_text(json.dumps({"rows": rows, "load_1min": loads}, indent=2) + "\n")


if __name__ == "__main__":
    main()
