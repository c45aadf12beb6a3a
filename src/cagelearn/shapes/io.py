"""Importing a user's object: a silhouette image or a polygon, normalised like library shapes.

Image rules (``shape_from_image``): grayscale, Otsu threshold, the background is the class that
covers most of the image border, specks (foreground pieces and holes smaller than
``min_speck_fraction`` of the largest piece) are dropped, and what remains must be one piece.
Pixel ``(row, col)`` becomes the point ``(col, -row)`` (y up); the traced outline is widened by
half a pixel so that the polygon covers the silhouette's pixels.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray
from shapely.errors import GEOSException
from shapely.geometry import LineString, Point, Polygon
from shapely.geometry.base import BaseGeometry

from cagelearn.shapes.record import (
    DEFAULT_CIRCUMRADIUS,
    ShapeRecord,
    as_single_polygon,
    normalize_polygon,
)

SIMPLIFY_FRACTION: float = 0.002
"""Outline simplification tolerance as a fraction of the silhouette's bounding-box diagonal."""

MIN_SIMPLIFY_PIXELS: float = 0.7
"""Smallest simplification tolerance in pixels (flattens the staircase of pixel outlines)."""


def _read_gray(image: str | os.PathLike | ArrayLike) -> tuple[NDArray[np.uint8], str]:
    """Grayscale ``uint8`` image ``(H, W)`` and a name for the source string."""
    if isinstance(image, str | os.PathLike):
        gray = cv2.imread(os.fspath(image), cv2.IMREAD_GRAYSCALE)
        if gray is None:
            raise ValueError(f"cannot read image file {os.fspath(image)!r}")
        return gray, Path(image).name
    arr = np.asarray(image)
    if (
        arr.ndim not in (2, 3)
        or (arr.ndim == 3 and arr.shape[2] not in (3, 4))
        or min(arr.shape[:2]) < 3
    ):
        raise ValueError(
            f"image must have shape (H, W), (H, W, 3) or (H, W, 4) with H, W >= 3; got {arr.shape}"
        )
    if arr.dtype != np.uint8:  # stretch any other dtype (bool, float, uint16 ...) to 0..255
        values = arr.astype(np.float64)
        span = np.ptp(values)
        scaled = (values - values.min()) * (255 / span) if span > 0 else np.zeros_like(values)
        arr = np.round(scaled).astype(np.uint8)
    if arr.ndim == 3:
        code = cv2.COLOR_BGR2GRAY if arr.shape[2] == 3 else cv2.COLOR_BGRA2GRAY
        arr = cv2.cvtColor(np.ascontiguousarray(arr), code)
    return arr, f"<array {arr.shape[0]}x{arr.shape[1]}>"


def silhouette_mask(gray: NDArray[np.uint8], min_speck_fraction: float = 0.02) -> NDArray[np.bool_]:
    """Object mask ``(H, W)`` of a grayscale image: one 8-connected piece, holes kept.

    Raises ``ValueError`` for an empty silhouette or one that falls into several large pieces.
    """
    if not 0 <= min_speck_fraction < 1:
        raise ValueError(f"min_speck_fraction must be in [0, 1), got {min_speck_fraction}")
    _, binary = cv2.threshold(gray, 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
    bright = binary > 0
    border = np.concatenate([bright[0], bright[-1], bright[1:-1, 0], bright[1:-1, -1]])
    foreground = ~bright if border.mean() >= 0.5 else bright
    n, labels, stats, _ = cv2.connectedComponentsWithStats(foreground.astype(np.uint8), None, 8)
    areas = stats[1:, cv2.CC_STAT_AREA]
    if n < 2:
        raise ValueError("empty silhouette: no object pixels after thresholding")
    large = np.flatnonzero(areas >= min_speck_fraction * areas.max())
    if large.size > 1:
        raise ValueError(f"the silhouette falls into {large.size} separate pieces; one is needed")
    mask = labels == large[0] + 1
    # fill holes smaller than a speck (background pieces that do not touch the border)
    _, bg_labels, bg_stats, _ = cv2.connectedComponentsWithStats((~mask).astype(np.uint8), None, 4)
    edge = np.unique(
        np.concatenate([bg_labels[0], bg_labels[-1], bg_labels[:, 0], bg_labels[:, -1]])
    )
    fill = bg_stats[:, cv2.CC_STAT_AREA] < min_speck_fraction * areas.max()
    fill[edge] = False
    fill[0] = False  # label 0 is the object itself in the background labelling
    return mask | fill[bg_labels]


def _traced(points: NDArray[np.int32], tolerance: float) -> BaseGeometry:
    """The region (or line, or point) a traced contour ``(n, 1, 2)`` encloses, y up, simplified
    by ``tolerance`` pixels."""
    xy = points.reshape(-1, 2).astype(np.float64) * np.array([1.0, -1.0])
    if len(xy) >= 3:
        return shapely.make_valid(Polygon(xy)).simplify(tolerance)
    return LineString(xy) if len(xy) == 2 else Point(xy[0])


def mask_to_polygon(mask: NDArray[np.bool_]) -> Polygon:
    """Polygon (pixel units, y up, holes kept) covering the one-piece ``mask`` ``(H, W)``.

    The traced contours run through the centres of boundary pixels: they are simplified (which
    also flattens the pixel staircase), then the outline is grown and the holes are shrunk by
    half a pixel (mitred) so that the polygon covers the pixels.
    """
    contours, hierarchy = cv2.findContours(
        mask.astype(np.uint8), cv2.RETR_CCOMP, cv2.CHAIN_APPROX_SIMPLE
    )
    rows, cols = np.nonzero(mask)
    size = np.hypot(np.ptp(rows), np.ptp(cols))
    tolerance = max(MIN_SIMPLIFY_PIXELS, SIMPLIFY_FRACTION * size)
    parents = hierarchy[0, :, 3]
    outer = [_traced(c, tolerance) for c, p in zip(contours, parents, strict=True) if p < 0]
    holes = [_traced(c, tolerance) for c, p in zip(contours, parents, strict=True) if p >= 0]
    grown = shapely.union_all(outer).buffer(0.5, join_style="mitre")
    if holes:
        grown = grown.difference(shapely.union_all(holes).buffer(-0.5, join_style="mitre"))
    return as_single_polygon(grown, "silhouette")


def _record(polygon: Polygon, circumradius: float | None, family: str, source: str) -> ShapeRecord:
    normalised = normalize_polygon(
        polygon, DEFAULT_CIRCUMRADIUS if circumradius is None else circumradius
    )
    digest = hashlib.sha1(normalised.wkb).hexdigest()[:10]
    return ShapeRecord(id=f"{family}-{digest}", family=family, source=source, polygon=normalised)


def shape_from_image(
    path_or_array: str | os.PathLike | ArrayLike,
    *,
    circumradius: float | None = None,
    min_speck_fraction: float = 0.02,
) -> ShapeRecord:
    """Object from a silhouette: a PNG/JPG file path or an array ``(H, W)``/``(H, W, 3|4)``.

    The object may be dark on light or light on dark (see module docstring for the rules). It is
    normalised to ``circumradius`` workspace units (default: middle of ``SIZE_RANGE``).

    Raises ``ValueError`` for an unreadable file, an empty silhouette or several large pieces.
    """
    gray, name = _read_gray(path_or_array)
    polygon = mask_to_polygon(silhouette_mask(gray, min_speck_fraction))
    return _record(polygon, circumradius, family="image", source=f"image:{name}")


def shape_from_polygon(
    exterior: ArrayLike,
    holes: Sequence[ArrayLike] = (),
    *,
    circumradius: float | None = None,
    family: str = "user",
    source: str = "polygon",
) -> ShapeRecord:
    """Object from an outline ``(n, 2)`` and hole outlines ``(m_k, 2)`` (any units, y up).

    Raises ``ValueError`` if the polygon is invalid (e.g. self-intersecting) or empty.
    """
    try:
        polygon = Polygon(
            np.asarray(exterior, dtype=np.float64), [np.asarray(h, dtype=np.float64) for h in holes]
        )
    except (ValueError, TypeError, GEOSException) as error:
        raise ValueError(f"exterior/holes do not form a polygon: {error}") from error
    return _record(as_single_polygon(polygon, "polygon"), circumradius, family, source)
