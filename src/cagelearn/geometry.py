"""Disk-union geometry shared by every part of cagelearn.

Conventions (see docs/conventions.md):

* Lengths are in *workspace units*. The workspace is the square
  ``[-WORKSPACE_HALF, WORKSPACE_HALF]^2``; at the 64x64 network input one unit is one pixel.
* A union of disks is a float64 array of shape ``(N, 3)`` holding ``x, y, r`` per row.
* Angles are in radians, counter-clockwise, y axis up.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

WORKSPACE_HALF: float = 32.0
"""Half the side of the square workspace, in workspace units (the workspace is 64 x 64)."""

Disks = NDArray[np.float64]
"""A union of disks, shape ``(N, 3)``: columns ``x, y, r``."""


def as_disks(disks: ArrayLike, name: str = "disks", allow_empty: bool = False) -> Disks:
    """Validate and return ``disks`` as a C-contiguous float64 ``(N, 3)`` array.

    Raises ``ValueError`` naming ``name`` for a wrong shape, non-finite values or radii <= 0.
    """
    arr = np.ascontiguousarray(disks, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{name} must have shape (N, 3) holding x, y, r; got shape {arr.shape}")
    if arr.shape[0] == 0 and not allow_empty:
        raise ValueError(f"{name} is empty: at least one disk is needed")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} holds non-finite values")
    if arr.shape[0] and np.min(arr[:, 2]) <= 0:
        raise ValueError(f"{name} has a radius <= 0 (min r = {np.min(arr[:, 2]):g})")
    return arr


def rotation_matrix(theta: float) -> NDArray[np.float64]:
    """2x2 matrix rotating column vectors counter-clockwise by ``theta`` radians."""
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


def transform_disks(disks: Disks, x: float = 0.0, y: float = 0.0, theta: float = 0.0) -> Disks:
    """Rotate ``disks`` by ``theta`` about the origin, then translate by ``(x, y)``."""
    out = np.array(disks, dtype=np.float64, copy=True)
    out[:, :2] = out[:, :2] @ rotation_matrix(theta).T + np.array([x, y])
    return out


def scale_disks(disks: Disks, factor: float) -> Disks:
    """Scale centres and radii of ``disks`` about the origin by ``factor`` (> 0)."""
    if not factor > 0:
        raise ValueError(f"scale factor must be > 0, got {factor}")
    return np.asarray(disks, dtype=np.float64) * factor


def clearance(a: Disks, b: Disks) -> float:
    """Signed distance between two disk unions: ``min_ij |p_i - q_j| - r_i - r_j``.

    Positive: the gap between them; zero or negative: they touch or overlap.
    """
    d = np.hypot(a[:, None, 0] - b[None, :, 0], a[:, None, 1] - b[None, :, 1])
    return float(np.min(d - a[:, None, 2] - b[None, :, 2]))


def signed_distance(points: ArrayLike, disks: Disks) -> NDArray[np.float64]:
    """Signed distance from ``points`` (shape ``(..., 2)``) to the union of ``disks``.

    Exact outside the union; inside it is ``min_i (|p - c_i| - r_i)``, a lower bound on the
    depth. Returns shape ``points.shape[:-1]``.
    """
    p = np.asarray(points, dtype=np.float64)
    flat = p.reshape(-1, 2)
    d = np.hypot(flat[:, None, 0] - disks[None, :, 0], flat[:, None, 1] - disks[None, :, 1])
    return np.min(d - disks[None, :, 2], axis=1).reshape(p.shape[:-1])


def bounding_radius(disks: Disks, center: ArrayLike = (0.0, 0.0)) -> float:
    """Radius of the smallest ball about ``center`` that holds every disk of ``disks``."""
    c = np.asarray(center, dtype=np.float64)
    return float(np.max(np.hypot(disks[:, 0] - c[0], disks[:, 1] - c[1]) + disks[:, 2]))
