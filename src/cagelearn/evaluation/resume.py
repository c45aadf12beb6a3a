"""Shaking results kept per configuration, so that a long escape run survives a kill: each
finished configuration's trials are written atomically under a key made of everything they
depend on, and read back (shape and values checked) by a rerun."""

from __future__ import annotations

import hashlib
import os
from collections.abc import Callable, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cagelearn.geometry import Disks
from cagelearn.simulation import ShakeParams


def job_key(object_disks: Disks, tools: Sequence[Disks], params: ShakeParams, seed: int,
            job: tuple[int, int], trials: int, worker: Callable[..., Any]) -> str:
    """A hex digest of one configuration's shaking job: the object, its tools, the physics,
    the seed, its place ``job`` (which seeds its trials), the trial count and the worker
    (function and bound keywords)."""
    digest = hashlib.sha256()
    for part in (object_disks, *tools):
        digest.update(np.ascontiguousarray(part, dtype=np.float64).tobytes())
        digest.update(b"|")
    func = getattr(worker, "func", worker)
    keywords = getattr(worker, "keywords", {})
    digest.update(repr((sorted(asdict(params).items()), seed, job, trials,
                        func.__module__, func.__qualname__, sorted(keywords.items()))).encode())
    return digest.hexdigest()[:32]


class TrialStore:
    """A folder of ``<key>.npy`` results (one configuration's trials each)."""

    def __init__(self, root: Path) -> None:
        self.root = root
        root.mkdir(parents=True, exist_ok=True)

    def get(self, key: str) -> NDArray[np.float64] | None:
        """The result kept under ``key``, or None (also for a damaged file, which is removed
        so that it is recomputed)."""
        path = self.root / f"{key}.npy"
        if not path.exists():
            return None
        try:
            value = np.load(path, allow_pickle=False)
        except (OSError, ValueError):
            path.unlink()
            return None
        if value.ndim != 2 or not np.all(np.isfinite(value)):
            path.unlink()
            return None
        return value

    def put(self, key: str, value: NDArray[np.float64]) -> None:
        """Keep ``value`` under ``key`` (written to a temporary file, then renamed)."""
        tmp = self.root / f"{key}.tmp.npy"
        np.save(tmp, np.asarray(value, dtype=np.float64))
        os.replace(tmp, self.root / f"{key}.npy")
