"""Process-level runtime settings of the entry points: how many torch threads to use.

A run's numbers depend on its torch thread count (``sweep_threads``), so the default (``auto``)
depends only on what the machine grants this process, never on what else runs on it: the cores
it may run on (``os.sched_getaffinity``), capped by a cgroup v2 CPU quota where one is set
(``/sys/fs/cgroup/cpu.max``, e.g. a container limited to 2 CPUs on a larger host).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

CGROUP_CPU_MAX = Path("/sys/fs/cgroup/cpu.max")
AUTO = "auto"


def affinity_cores() -> int:
    """The cores this process may run on (``os.cpu_count()`` where there is no affinity)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def cgroup_cpu_quota(path: Path | None = None) -> float | None:
    """CPUs granted by the cgroup v2 quota at ``path`` (default :data:`CGROUP_CPU_MAX`;
    ``"<quota> <period>"`` in µs each): quota / period; None without a file, with ``max`` (no
    limit) or an unreadable one."""
    try:
        quota, period = (path or CGROUP_CPU_MAX).read_text().split()[:2]
        return None if quota == "max" else int(quota) / int(period)
    except (OSError, ValueError):
        return None


def usable_cores(quota_path: Path | None = None) -> int:
    """The cores this process may use: :func:`affinity_cores`, at most the cgroup quota rounded
    up (at least 1). A property of the machine and the launch, not of its load."""
    cores = affinity_cores()
    quota = cgroup_cpu_quota(quota_path)
    if quota is not None:
        cores = min(cores, math.ceil(quota))
    return max(1, cores)


def resolve_num_threads(setting: int | str | None) -> int | None:
    """The ``torch.set_num_threads`` value for a config's ``num_threads``.

    ``None``: leave torch's default (one per core). A positive int: itself. ``"auto"``:
    :func:`usable_cores`, whatever else the machine runs, so that the same command gives the
    same numbers idle or busy. On a shared machine, set it (``num_threads=1``, as
    ``scale=medium`` does): several threads on cores that other jobs keep busy wait on each
    other (a training step of the default net ran at ~1,200 samples/s on 1 thread but ~150 on
    2 while other jobs shared the 2 cores, docs/models.md; ~2,100 on 2 threads when idle).
    """
    if setting is None:
        return None
    if setting == AUTO:
        return usable_cores()
    if isinstance(setting, bool) or not isinstance(setting, int) or setting < 1:
        raise ValueError(f"num_threads must be a positive int, 'auto' or null; got {setting!r}")
    return setting
