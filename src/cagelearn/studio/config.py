"""The studio's settings: where it writes, how much it accepts, what it plans with."""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path

DEFAULT_PORT = 8765
DEFAULT_MAX_UPLOAD_BYTES = 8 * 1024 * 1024
"""Largest upload accepted (bytes); bigger ones are refused before they are read in full."""


@dataclass(frozen=True)
class StudioConfig:
    """Settings of one studio server.

    Attributes:
        run_dir: the run's own folder; every file the server writes lies under it.
        data_root: the dataset whose training objects lend transferred cages and whose
            labeller resolution certifies (as the query CLI does).
        max_upload_bytes: largest upload accepted.
        max_sessions: sessions kept at once (the least recently used is dropped beyond).
        load_networks: load the shipped networks (p_cage, predicted Q_cl, heatmaps).
    """

    run_dir: Path
    data_root: Path
    max_upload_bytes: int = DEFAULT_MAX_UPLOAD_BYTES
    max_sessions: int = 32
    load_networks: bool = True


def new_run_dir(outputs_root: str | os.PathLike = "outputs/studio") -> Path:
    """A fresh run folder ``<outputs_root>/<date>_<time>_<pid>[-n]`` (created)."""
    stamp = f"{time.strftime('%Y-%m-%d_%H-%M-%S')}_{os.getpid()}"
    Path(outputs_root).mkdir(parents=True, exist_ok=True)
    for n in range(1, 1000):
        path = Path(outputs_root) / (stamp if n == 1 else f"{stamp}-{n}")
        try:
            path.mkdir()
        except FileExistsError:
            continue
        return path.resolve()
    raise RuntimeError(f"no fresh run folder under {outputs_root}")
