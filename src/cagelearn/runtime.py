"""Process-level runtime settings of the entry points: how many torch threads to use."""

from __future__ import annotations

import os
import time
from pathlib import Path

PROC_STAT = Path("/proc/stat")
AUTO = "auto"


def _cpu_times() -> tuple[int, int] | None:
    """(idle, total) jiffies of all CPUs from ``/proc/stat`` (None where there is none)."""
    try:
        fields = PROC_STAT.read_text().splitlines()[0].split()
    except OSError:
        return None
    values = [int(v) for v in fields[1:9]]  # user nice system idle iowait irq softirq steal
    return values[3] + values[4], sum(values)


def idle_cores(interval: float = 0.25) -> float | None:
    """Number of CPU cores left idle by every process over the next ``interval`` seconds
    (time stolen by other VMs counts as busy); None where ``/proc/stat`` is missing."""
    before = _cpu_times()
    if before is None:
        return None
    time.sleep(interval)
    after = _cpu_times()
    if after is None or after[1] <= before[1]:
        return None
    idle_share = (after[0] - before[0]) / (after[1] - before[1])
    return idle_share * (os.cpu_count() or 1)


def resolve_num_threads(setting: int | str | None) -> int | None:
    """The ``torch.set_num_threads`` value for a config's ``num_threads``.

    ``None``: leave torch's default (one per core). A positive int: itself. ``"auto"``: the
    cores this process may use that are idle right now, at least 1. Several threads on cores
    that other jobs keep busy wait on each other: a training step of the default net ran at
    ~1,200 samples/s on 1 thread but ~150 on 2 while other jobs shared the 2 cores
    (docs/models.md), and ~2,100 on 2 threads when they were idle.
    """
    if setting is None:
        return None
    if setting == AUTO:
        usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None
        usable = usable or os.cpu_count() or 1
        idle = idle_cores()
        return usable if idle is None else max(1, min(usable, int(idle + 0.5)))
    if isinstance(setting, bool) or not isinstance(setting, int) or setting < 1:
        raise ValueError(f"num_threads must be a positive int, 'auto' or null; got {setting!r}")
    return setting
