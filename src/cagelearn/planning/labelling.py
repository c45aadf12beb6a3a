"""The planner's labellers: a coarse grid that screens, the full grid that verifies.

Both are :class:`cagelearn.caging.grid.GridObject` floods (exact at their resolution), run on
``n_threads`` threads: the numba kernels release the GIL, and each label is independent, so the
labels do not depend on the thread count or on scheduling.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from types import TracebackType

from cagelearn.caging.grid import DEFAULT_CELLS_PER_RADIUS, GridObject
from cagelearn.caging.labels import CageLabel
from cagelearn.geometry import Disks
from cagelearn.planning.result import Certificate

SCREEN_CELLS_PER_RADIUS: float = 10.0
"""The screen's grid (about 30x fewer nodes than the default 32 cells per radius). On the
shipped test objects every configuration in C_cage at full resolution also had a coarse Q_cl
below its collision offset (docs/planning.md)."""


def default_threads() -> int:
    """The cores this process may use."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return os.cpu_count() or 1


class ThreadedLabeller:
    """Grid labels of one object among many tool sets, on a thread pool.

    Args:
        object_disks: the object ``(N, 3)`` at its identity pose.
        cells_per_radius, n_theta: the grid (see :func:`cagelearn.caging.grid.grid_resolution`).
        n_threads: threads of the pool (shared by every call; close it with ``close()`` or use
            the labeller as a context manager).
    """

    def __init__(self, object_disks: Disks, cells_per_radius: float = DEFAULT_CELLS_PER_RADIUS,
                 n_theta: int | None = None, n_threads: int | None = None) -> None:
        self.grid = GridObject(object_disks, cells_per_radius=cells_per_radius, n_theta=n_theta)
        self.cells_per_radius = float(cells_per_radius)
        self._pool = ThreadPoolExecutor(max_workers=n_threads or default_threads())

    def labels(self, tool_disks: Sequence[Disks]) -> list[CageLabel]:
        """One label per tool set ``(M_k, 3)``, in order."""
        return list(self._pool.map(self.grid.label, tool_disks))

    def certificate(self, label: CageLabel) -> Certificate:
        """``label`` with this labeller's resolution."""
        res = self.grid.resolution
        return Certificate.of(label, self.cells_per_radius, res.step, res.n_theta)

    def close(self) -> None:
        """Shut the thread pool down."""
        self._pool.shutdown(wait=True)

    def __enter__(self) -> ThreadedLabeller:
        return self

    def __exit__(self, kind: type[BaseException] | None, value: BaseException | None,
                 traceback: TracebackType | None) -> None:
        self.close()


def passes_screen(label: CageLabel) -> bool:
    """A coarse label that may hide a cage: no collision and a Q_cl strictly below the collision
    offset (a configuration that escapes at every offset up to contact has ``q_cl == eps_col``,
    the flood's cap)."""
    return not label.collision and label.q_cl < label.eps_col * (1.0 - 1e-9)
