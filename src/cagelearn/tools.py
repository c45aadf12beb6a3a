"""Caging tools: straight lines of equal disks (a disk, a short bar, a long bar ...).

A tool has a *kind* (how many disks, their diameter ``ct_d`` and spacing) and a *pose*
``(x, y, theta)``: the centre of the line and its direction, in workspace units and radians.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cagelearn.geometry import Disks

DEFAULT_TOOL_DIAMETER: float = 4.0
"""Default caging-tool disk diameter ``ct_d`` in workspace units (4 px at 64x64)."""


@dataclass(frozen=True)
class ToolKind:
    """A caging tool shape: ``n_disks`` disks of ``diameter`` on a line, ``spacing`` apart."""

    name: str
    n_disks: int
    diameter: float = DEFAULT_TOOL_DIAMETER
    spacing: float | None = None  # centre-to-centre distance; default diameter / 2 (a solid bar)

    def __post_init__(self) -> None:
        if self.n_disks < 1:
            raise ValueError(f"tool kind {self.name!r}: n_disks must be >= 1, got {self.n_disks}")
        if not self.diameter > 0:
            raise ValueError(f"tool kind {self.name!r}: diameter must be > 0, got {self.diameter}")
        if self.spacing is not None and not self.spacing > 0:
            raise ValueError(f"tool kind {self.name!r}: spacing must be > 0, got {self.spacing}")

    @property
    def pitch(self) -> float:
        """Centre-to-centre distance of neighbouring disks."""
        return self.diameter / 2 if self.spacing is None else self.spacing

    @property
    def length(self) -> float:
        """Overall length of the tool along its axis."""
        return (self.n_disks - 1) * self.pitch + self.diameter

    @property
    def half_extent(self) -> float:
        """Distance from the tool's reference point to its farthest boundary point."""
        return (self.n_disks - 1) * self.pitch / 2 + self.diameter / 2

    def local_disks(self) -> Disks:
        """The tool's disks at pose (0, 0, 0), shape ``(n_disks, 3)``, centred on the origin."""
        offsets = (np.arange(self.n_disks) - (self.n_disks - 1) / 2) * self.pitch
        return np.column_stack(
            [offsets, np.zeros(self.n_disks), np.full(self.n_disks, self.diameter / 2)]
        )

    def disks(self, pose: ArrayLike) -> Disks:
        """The tool's disks at ``pose = (x, y, theta)``, shape ``(n_disks, 3)``."""
        x, y, theta = np.asarray(pose, dtype=np.float64)
        local = self.local_disks()
        c, s = np.cos(theta), np.sin(theta)
        return np.column_stack(
            [x + c * local[:, 0], y + s * local[:, 0], local[:, 2]]
        )


def default_tool_kinds(diameter: float = DEFAULT_TOOL_DIAMETER) -> tuple[ToolKind, ...]:
    """The three kinds of the paper: a disk, a short bar (3 disks) and a long bar (5 disks)."""
    return (
        ToolKind("disk", 1, diameter),
        ToolKind("short_bar", 3, diameter),
        ToolKind("long_bar", 5, diameter),
    )


def tool_disks_per_tool(
    kinds: Sequence[ToolKind], kind_ids: ArrayLike, poses: ArrayLike
) -> list[NDArray[np.float64]]:
    """One ``(n_disks, 3)`` array per tool.

    ``kind_ids`` (shape ``(n,)``) index ``kinds``; ``poses`` has shape ``(n, 3)``. Entries with a
    negative kind id are padding and are skipped.
    """
    ids = np.asarray(kind_ids, dtype=np.int64).reshape(-1)
    p = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
    if ids.shape[0] != p.shape[0]:
        raise ValueError(f"{ids.shape[0]} tool kind ids but {p.shape[0]} poses")
    return [kinds[k].disks(pose) for k, pose in zip(ids, p, strict=True) if k >= 0]


def tools_to_disks(kinds: Sequence[ToolKind], kind_ids: ArrayLike, poses: ArrayLike) -> Disks:
    """All disks of a set of tools, shape ``(sum n_disks, 3)`` (see :func:`tool_disks_per_tool`)."""
    parts = tool_disks_per_tool(kinds, kind_ids, poses)
    return np.concatenate(parts) if parts else np.zeros((0, 3))
