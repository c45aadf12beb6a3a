"""Approximating a planar shape by a union of at most N disks inscribed in it.

Method (:func:`approximate_by_disks`):

1. Rasterise the polygon (holes kept) on a square grid of side ``pixel`` (default: the
   circumradius about the centroid / 200).
2. Euclidean distance transform inside; candidate centres are the pixels on the discrete medial
   axis (no 8-neighbour's inscribed disk contains theirs), so every candidate is a locally maximal
   inscribed disk. Each candidate's radius is its *exact* distance to the polygon boundary
   (shapely), so every disk lies inside the shape.
3. Lazy greedy maximum coverage: repeatedly add the candidate covering the most not-yet-covered
   pixels (coverage gains only shrink, so stale gains are valid upper bounds).

The approximation error ``a_e = (A_org - A_app) / A_org`` uses the exact polygon area and the
exact disk-union area (:func:`union_area`), so it is >= 0 up to floating-point rounding.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass

import cv2
import numba
import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray
from scipy.ndimage import distance_transform_edt
from shapely.geometry import Polygon

from cagelearn.geometry import Disks, as_disks

PIXELS_PER_CIRCUMRADIUS: float = 200.0
"""Default raster resolution: ``pixel = circumradius / PIXELS_PER_CIRCUMRADIUS``."""

MAX_RASTER_CELLS: int = 16_000_000
"""Largest raster (cells) :func:`approximate_by_disks` accepts; a smaller ``pixel`` is refused."""

_RIDGE_SLOPE: float = 0.8
"""A pixel is on the medial axis unless a neighbour at step ``h`` has an EDT >= its own + 0.8 h.

Off the medial axis the EDT rises by >= cos(22.5 deg) h ~= 0.92 h towards one of the 8
neighbours, so 0.8 keeps the ridge (a band a few pixels wide) and drops the smooth slopes.
"""

_FILL_SHIFT: int = 8
"""Fractional bits of the vertex coordinates handed to ``cv2.fillPoly``."""


@dataclass(frozen=True)
class DiskApproximation:
    """A shape approximated by disks inscribed in it.

    ``disks``: ``(k, 3)`` float64 ``x, y, r`` in the polygon's units, in the order chosen (largest
    coverage gain first); ``area_original``: exact polygon area; ``area_approx``: exact area of the
    disk union; ``a_e = (area_original - area_approx) / area_original``.
    """

    disks: Disks
    a_e: float
    area_original: float
    area_approx: float


def approximate_by_disks(
    polygon: Polygon, max_disks: int = 100, *, pixel: float | None = None
) -> DiskApproximation:
    """Approximate ``polygon`` (holes kept) by at most ``max_disks`` disks inside it.

    ``pixel`` is the raster cell side used to choose the disks (default circumradius / 200);
    it bounds the selection's resolution only: radii are exact distances to the boundary and
    the areas are exact. Deterministic.
    """
    _check_polygon(polygon)
    if isinstance(max_disks, bool) or not isinstance(max_disks, (int, np.integer)) or max_disks < 1:
        raise ValueError(f"max_disks must be an integer >= 1, got {max_disks!r}")
    if pixel is None:
        pixel = _circumradius(polygon) / PIXELS_PER_CIRCUMRADIUS
    elif not (np.isfinite(pixel) and pixel > 0):
        raise ValueError(f"pixel must be a finite number > 0, got {pixel!r}")

    mask, origin = _rasterise(polygon, float(pixel))
    rows, cols = _medial_axis_pixels(mask)
    centres = origin + np.column_stack([cols, rows]) * pixel
    shapely.prepare(polygon)
    inside = shapely.contains_xy(polygon, centres[:, 0], centres[:, 1])
    radii = shapely.distance(polygon.boundary, shapely.points(centres))
    if not np.any(inside):
        raise ValueError(
            f"pixel={pixel!r} is too coarse for this polygon: no medial-axis pixel lies inside it"
        )
    # disks thinner than a cell only cover single boundary cells: drop them unless nothing is left
    keep = inside & (radii >= min(pixel, float(np.max(radii[inside]))))
    chosen = _greedy_cover(mask, rows[keep], cols[keep], radii[keep] / pixel, int(max_disks))
    disks = np.column_stack([centres[keep][chosen], radii[keep][chosen]])
    area_original = float(polygon.area)
    area_approx = union_area(disks)
    return DiskApproximation(
        disks=disks,
        a_e=(area_original - area_approx) / area_original,
        area_original=area_original,
        area_approx=area_approx,
    )


def union_area(disks: ArrayLike) -> float:
    """Exact area of the union of ``disks`` (``(N, 3)`` ``x, y, r``), by Green's theorem.

    The union's boundary is made of circle arcs not covered by other disks; the area is
    ``1/2 * sum of the integral of (x dy - y dx)`` over those arcs. Exact up to floating-point
    rounding (no discretisation). Cost O(N^2 log N).
    """
    d = np.unique(as_disks(disks), axis=0)
    x, y, r = d.T
    dist = np.hypot(x[None, :] - x[:, None], y[None, :] - y[:, None])
    inside = (dist + r[:, None] <= r[None, :]) & ~np.eye(len(d), dtype=bool)  # [i, j]: i in j
    # drop each disk inside another; of disks inside each other (equal up to rounding) keep
    # the first
    earlier = np.arange(len(d))[None, :] < np.arange(len(d))[:, None]
    d = d[~(inside & (~inside.T | earlier)).any(axis=1)]
    x, y, r = d.T
    dx, dy = x[None, :] - x[:, None], y[None, :] - y[:, None]
    dist = np.hypot(dx, dy)
    crossing = (dist < r[:, None] + r[None, :]) & (dist > np.abs(r[:, None] - r[None, :]))
    with np.errstate(divide="ignore", invalid="ignore"):  # only crossing pairs are used
        # half-angle, seen from disk i's centre, of the arc of circle i inside disk j
        half = np.arccos(
            np.clip((r[:, None] ** 2 + dist**2 - r[None, :] ** 2) / (2 * r[:, None] * dist), -1, 1)
        )
    total = 0.0
    for i in range(len(d)):
        js = np.flatnonzero(crossing[i])
        arcs = _uncovered_arcs(np.arctan2(dy[i, js], dx[i, js]), half[i, js])
        a, b = arcs[:, 0], arcs[:, 1]
        total += 0.5 * float(
            np.sum(
                r[i] ** 2 * (b - a)
                + x[i] * r[i] * (np.sin(b) - np.sin(a))
                - y[i] * r[i] * (np.cos(b) - np.cos(a))
            )
        )
    return total


def _uncovered_arcs(phi: NDArray[np.float64], half: NDArray[np.float64]) -> NDArray[np.float64]:
    """Angle intervals ``(m, 2)`` of a circle left free by covered arcs ``phi +- half``."""
    two_pi = 2 * np.pi
    start = np.mod(phi - half, two_pi)
    end = start + 2 * half
    wraps = end > two_pi
    starts = np.concatenate([start, np.zeros(np.count_nonzero(wraps))])
    ends = np.concatenate([np.minimum(end, two_pi), end[wraps] - two_pi])
    order = np.argsort(starts, kind="stable")
    free = []
    reach = 0.0
    for s, e in zip(starts[order], ends[order], strict=True):
        if s > reach:
            free.append((reach, s))
        reach = max(reach, e)
    if reach < two_pi:
        free.append((reach, two_pi))
    return np.array(free, dtype=np.float64).reshape(-1, 2)


def _check_polygon(polygon: Polygon) -> None:
    if not isinstance(polygon, Polygon):
        raise ValueError(f"polygon must be a shapely Polygon, got {type(polygon).__name__}")
    if polygon.is_empty:
        raise ValueError("polygon is empty")
    if not polygon.is_valid:
        raise ValueError(f"polygon is invalid: {shapely.is_valid_reason(polygon)}")


def _circumradius(polygon: Polygon) -> float:
    """Largest distance from the polygon's centroid to its exterior vertices."""
    c = np.asarray(polygon.centroid.coords[0])
    return float(np.max(np.hypot(*(np.asarray(polygon.exterior.coords) - c).T)))


def _rasterise(polygon: Polygon, pixel: float) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
    """Boolean raster of ``polygon`` (holes cleared) with an empty margin of >= 2 cells.

    Cell ``(row i, col j)`` has its centre at ``origin + (j, i) * pixel`` (rows along +y); the
    centroid is a cell centre, so moving the polygon moves the cells with it.
    """
    minx, miny, maxx, maxy = polygon.bounds
    centroid = np.asarray(polygon.centroid.coords[0])
    below = np.ceil((centroid - [minx, miny]) / pixel) + 2
    above = np.ceil(([maxx, maxy] - centroid) / pixel) + 2
    origin = centroid - below * pixel
    width, height = (below + above + 1).astype(int)
    if width * height > MAX_RASTER_CELLS:
        raise ValueError(
            f"pixel={pixel!r} gives a {height}x{width} raster (> {MAX_RASTER_CELLS} cells)"
        )
    scale = 2**_FILL_SHIFT / pixel

    def ring_points(ring: shapely.LinearRing) -> NDArray[np.int32]:
        pts = np.round((np.asarray(ring.coords)[:, :2] - origin) * scale)
        return pts.astype(np.int32).reshape(-1, 1, 2)

    img = np.zeros((height, width), dtype=np.uint8)
    cv2.fillPoly(img, [ring_points(polygon.exterior)], 1, lineType=cv2.LINE_8, shift=_FILL_SHIFT)
    holes = [ring_points(h) for h in polygon.interiors]
    if holes:
        cv2.fillPoly(img, holes, 0, lineType=cv2.LINE_8, shift=_FILL_SHIFT)
    return img.astype(bool), origin


def _medial_axis_pixels(mask: NDArray[np.bool_]) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Rows and columns of the inside pixels whose inscribed disk no 8-neighbour's disk contains.

    A neighbour at step ``h`` contains the pixel's disk when its EDT is >= the pixel's + h; the
    test uses the slack :data:`_RIDGE_SLOPE` to absorb the EDT's discretisation.
    """
    edt = distance_transform_edt(mask)
    padded = np.pad(edt, 1)
    ridge = mask.copy()
    h, w = mask.shape
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if di == 0 and dj == 0:
                continue
            neighbour = padded[1 + di : 1 + di + h, 1 + dj : 1 + dj + w]
            ridge &= neighbour - edt < _RIDGE_SLOPE * np.hypot(di, dj)
    return np.nonzero(ridge)


@numba.njit(cache=True, nogil=True)
def _greedy_cover(
    mask: NDArray[np.bool_],
    rows: NDArray[np.intp],
    cols: NDArray[np.intp],
    radii_px: NDArray[np.float64],
    max_disks: int,
) -> NDArray[np.int64]:
    """Indices of up to ``max_disks`` candidates chosen by lazy greedy maximum pixel coverage.

    Candidate ``k`` is a disk centred at cell ``(rows[k], cols[k])`` of radius ``radii_px[k]``
    cells; its gain is the number of not-yet-covered inside cells whose centres it holds. Ties go
    to the lower index, so the choice is deterministic.
    """
    height, width = mask.shape
    todo = np.zeros((height, width + 1), dtype=np.int32)  # row-wise prefix sums of uncovered cells
    for i in range(height):
        for j in range(width):
            todo[i, j + 1] = todo[i, j] + mask[i, j]
    # pi (r + 1/sqrt 2)^2 bounds the number of cell centres in a disk of radius r cells
    heap = [(-np.pi * (radii_px[k] + np.sqrt(0.5)) ** 2, k) for k in range(len(radii_px))]
    heapq.heapify(heap)
    chosen = np.empty(max_disks, dtype=np.int64)
    n_chosen = 0
    while heap and n_chosen < max_disks:
        _, k = heapq.heappop(heap)
        ci, cj, r = rows[k], cols[k], radii_px[k]
        gain = 0
        for i in range(max(ci - int(r), 0), min(ci + int(r) + 1, height)):
            j0, j1 = _row_span(i - ci, cj, r, width)
            if j0 <= j1:
                gain += todo[i, j1 + 1] - todo[i, j0]
        if gain == 0:
            continue
        if heap and gain < -heap[0][0]:
            heapq.heappush(heap, (-float(gain), k))
            continue
        for i in range(max(ci - int(r), 0), min(ci + int(r) + 1, height)):
            j0, j1 = _row_span(i - ci, cj, r, width)
            if j0 <= j1:
                todo[i, j1 + 2 :] -= todo[i, j1 + 1] - todo[i, j0]
                todo[i, j0 + 1 : j1 + 2] = todo[i, j0]
        chosen[n_chosen] = k
        n_chosen += 1
    return chosen[:n_chosen]


@numba.njit(cache=True, nogil=True)
def _row_span(di: int, cj: int, r: float, width: int) -> tuple[int, int]:
    """Columns ``j0..j1`` (clipped to the raster) of the cells ``di`` rows off a disk's centre
    cell whose centres lie in the disk of radius ``r`` cells centred on column ``cj``."""
    half = int(np.sqrt(max(r * r - di * di, 0.0)))
    return max(cj - half, 0), min(cj + half, width - 1)
