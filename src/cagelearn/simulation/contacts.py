"""Geometry the shaking simulation checks after every physics step: overlaps of object and tool
disks, and the three escape tests' regions.

Hull and overlap checks run as one compiled kernel (:func:`scene_checks`) on a few hundred disk
pairs, so the check costs microseconds beside the engine's step.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import ConvexHull, QhullError

from cagelearn.geometry import Disks, as_disks


def outside_hull(point: tuple[float, float], points: Sequence[tuple[float, float]]) -> bool:
    """Whether ``point`` lies outside the convex hull of ``points`` (at least one): seen from
    ``point`` the others leave an angular gap wider than pi."""
    px, py = point
    angles = sorted(math.atan2(y - py, x - px) for x, y in points)
    gaps = [b - a for a, b in itertools.pairwise(angles)]
    gaps.append(angles[0] + 2 * math.pi - angles[-1])
    return max(gaps) > math.pi


def hull_vertices(centres: NDArray[np.float64]) -> NDArray[np.float64]:
    """The vertices ``(V, 2)`` of the convex hull of ``centres`` ``(P, 2)``, counter-clockwise
    (collinear centres: the two ends; one centre: itself)."""
    if len(centres) >= 3:
        try:
            return centres[ConvexHull(centres).vertices]
        except QhullError:  # collinear (a line of disks)
            pass
    axis = centres[-1] - centres[0]
    proj = centres @ axis
    return centres[[int(np.argmin(proj)), int(np.argmax(proj))]]


def object_centre(disks: Disks) -> NDArray[np.float64]:
    """The object's centre of mass ``(2,)``: the disks' area-weighted mean centre (the body's
    centre in the simulation; overlaps count twice)."""
    areas = disks[:, 2] ** 2
    return (areas[:, None] * disks[:, :2]).sum(axis=0) / areas.sum()


def starts_inside(object_disks: ArrayLike, tools: Sequence[ArrayLike]) -> bool:
    """Whether the object's centre lies inside the convex hull of the tool disk centres at the
    start (else the hull test fires at once)."""
    obj = as_disks(object_disks, "object_disks")
    centres = np.concatenate([as_disks(t, "tool disks")[:, :2] for t in tools])
    return not outside_hull(tuple(object_centre(obj)), centres.tolist())


def penetration(object_disks: Disks, tool_disks: Disks) -> tuple[float, float]:
    """The deepest overlap of an object disk and a tool disk (``(N, 3)``, ``(M, 3)``): its depth
    ``max(0, r_i + rho_j - |p_i - q_j|)`` in workspace units, and the largest depth relative to
    the smaller radius of its pair (1: the smaller disk's centre reached the other's rim; 2: it
    went all the way in). 0 and 0 when no disks overlap."""
    depth, relative, _ = _overlaps(np.ascontiguousarray(object_disks, dtype=np.float64),
                                   np.ascontiguousarray(tool_disks, dtype=np.float64),
                                   np.zeros((0, 2)), 0.0)
    return depth, relative


@numba.njit(cache=True, nogil=True)
def _hull_distance(x: float, y: float, hull: NDArray[np.float64]) -> float:
    """Signed distance of ``(x, y)`` from the convex polygon ``hull`` ``(V, 2)`` (counter-
    clockwise; V = 1 a point, V = 2 a segment): negative inside."""
    n = hull.shape[0]
    best = np.inf
    inside = n >= 3
    for i in range(n):
        ax, ay = hull[i, 0], hull[i, 1]
        bx, by = hull[(i + 1) % n, 0], hull[(i + 1) % n, 1]
        ex, ey = bx - ax, by - ay
        length2 = ex * ex + ey * ey
        t = 0.0 if length2 == 0 else min(1.0, max(0.0, ((x - ax) * ex + (y - ay) * ey)
                                                   / length2))
        dx, dy = x - ax - t * ex, y - ay - t * ey
        best = min(best, math.sqrt(dx * dx + dy * dy))
        if ex * (y - ay) - ey * (x - ax) < 0:
            inside = False
    return -best if inside else best


@numba.njit(cache=True, nogil=True)
def _overlaps(obj: NDArray[np.float64], tools: NDArray[np.float64], hull: NDArray[np.float64],
              hull_radius: float) -> tuple[float, float, float]:
    """Deepest overlap (units), deepest relative overlap, and the least gap of an object disk to
    the hull polygon ``hull`` grown by ``hull_radius`` (inf without a hull)."""
    depth, relative, gap = 0.0, 0.0, np.inf
    for i in range(obj.shape[0]):
        x, y, r = obj[i, 0], obj[i, 1], obj[i, 2]
        for j in range(tools.shape[0]):
            dx, dy = x - tools[j, 0], y - tools[j, 1]
            overlap = r + tools[j, 2] - math.sqrt(dx * dx + dy * dy)
            if overlap > 0:
                depth = max(depth, overlap)
                relative = max(relative, overlap / min(r, tools[j, 2]))
        if hull.shape[0] > 0:
            gap = min(gap, _hull_distance(x, y, hull) - hull_radius - r)
    return depth, relative, gap


@numba.njit(cache=True, nogil=True)
def scene_checks(obj_local: NDArray[np.float64], x: float, y: float, angle: float,
                 tools: NDArray[np.float64], hull: NDArray[np.float64], hull_radius: float,
                 tx: float, ty: float) -> tuple[float, float, float]:
    """The object's disks ``obj_local`` ``(N, 3)`` at pose ``(x, y, angle)`` against the tool
    disks ``tools`` ``(M, 3)`` shifted by ``(tx, ty)`` (units): deepest overlap (units), deepest
    relative overlap, and the least gap of an object disk to the tools' hull (``hull``
    ``(V, 2)`` of tool centres, shifted alike, grown by ``hull_radius``): > 0 when every object
    disk lies outside it. The object is moved into the tools' frame, so the shift costs
    nothing."""
    c, s = math.cos(angle), math.sin(angle)
    moved = np.empty_like(obj_local)
    for i in range(obj_local.shape[0]):
        px, py = obj_local[i, 0], obj_local[i, 1]
        moved[i, 0] = c * px - s * py + x - tx
        moved[i, 1] = s * px + c * py + y - ty
        moved[i, 2] = obj_local[i, 2]
    return _overlaps(moved, tools, hull, hull_radius)
