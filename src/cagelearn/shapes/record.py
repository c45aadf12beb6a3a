"""The shape record and the normalisation every object goes through.

A normalised object is a single valid shapely ``Polygon`` (holes allowed) in workspace units with
its area centroid at the origin, its exterior counter-clockwise and its circumradius (largest
distance from the origin to the boundary) equal to the size asked for.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry import Polygon
from shapely.geometry.base import BaseGeometry
from shapely.geometry.polygon import orient

SIZE_RANGE: tuple[float, float] = (8.0, 14.0)
"""Range of object circumradii in workspace units; library sizes are drawn uniformly from it."""

DEFAULT_CIRCUMRADIUS: float = (SIZE_RANGE[0] + SIZE_RANGE[1]) / 2
"""Circumradius given to imported objects when none is asked for (middle of ``SIZE_RANGE``)."""


@dataclass(frozen=True)
class ShapeRecord:
    """One object of the library.

    Attributes:
        id: stable name, e.g. ``"star-00042"`` (family and library index).
        family: the generator family, e.g. ``"star"``, ``"glyph"``, ``"named"``, ``"image"``.
        source: how it was made, e.g. ``"procedural:star(points=5,...)"``,
            ``"font:DejaVuSans.ttf:glyph 'G'"`` or ``"image:duck.png"``.
        polygon: the normalised outline in workspace units (see module docstring).
    """

    id: str
    family: str
    source: str
    polygon: Polygon

    def __post_init__(self) -> None:
        if not isinstance(self.polygon, Polygon) or self.polygon.is_empty:
            raise ValueError(f"shape {self.id!r}: polygon must be a non-empty shapely Polygon")

    @property
    def circumradius(self) -> float:
        """Largest distance from the origin to the boundary, in workspace units."""
        return circumradius(self.polygon)


def as_single_polygon(geometry: BaseGeometry, name: str = "object") -> Polygon:
    """Return ``geometry`` as one valid, non-empty ``Polygon`` or raise ``ValueError``.

    A ``MultiPolygon`` or ``GeometryCollection`` of several pieces with area is refused with the
    number of separate components in the message; one with exactly one such piece is unwrapped
    (stray zero-area lines and points are ignored).
    """
    if geometry.is_empty:
        raise ValueError(f"{name} is empty")
    if not isinstance(geometry, Polygon):
        parts = [g for g in getattr(geometry, "geoms", [geometry]) if g.area > 0]
        if not parts:
            raise ValueError(f"{name} has zero area (a {geometry.geom_type})")
        if len(parts) > 1:
            raise ValueError(f"{name} has {len(parts)} separate components; one is needed")
        geometry = parts[0]
        if not isinstance(geometry, Polygon):
            raise ValueError(f"{name} is a {geometry.geom_type}, not a polygon")
    if not geometry.is_valid:
        raise ValueError(f"{name} is not a valid polygon: {shapely.is_valid_reason(geometry)}")
    if not geometry.area > 0:
        raise ValueError(f"{name} has zero area")
    return geometry


def has_neck(polygon: Polygon, width: float) -> bool:
    """True if ``polygon`` has a neck narrower than ``width``: eroding it by ``width / 2`` splits
    it into several pieces (thin appendages that just vanish do not count)."""
    eroded = polygon.buffer(-width / 2)
    return len(getattr(eroded, "geoms", [eroded])) > 1


def circumradius(polygon: Polygon) -> float:
    """Largest distance from the origin to the boundary of ``polygon`` (attained at a vertex)."""
    xy = shapely.get_coordinates(polygon.exterior)
    return float(np.sqrt(np.max(np.einsum("ij,ij->i", xy, xy))))


def polygon_frame(polygon: Polygon) -> tuple[NDArray[np.float64], float]:
    """The frame normalisation uses: the area centroid ``(2,)`` and the largest distance from it
    to the exterior (the polygon's units)."""
    centre = np.array(polygon.centroid.coords[0])
    extent = np.sqrt(np.max(np.sum((shapely.get_coordinates(polygon.exterior) - centre) ** 2, 1)))
    return centre, float(extent)


def normalize_polygon(polygon: BaseGeometry, circumradius: float, rotation: float = 0.0) -> Polygon:
    """Centre ``polygon`` on its area centroid, turn it and scale it to ``circumradius``.

    Args:
        polygon: one connected polygon (holes allowed), any units.
        circumradius: wanted largest distance from the origin to the boundary (> 0), in
            workspace units.
        rotation: counter-clockwise turn about the centroid, radians.

    Returns a valid ``Polygon`` with centroid at the origin and a counter-clockwise exterior.
    Raises ``ValueError`` for an invalid, empty or multi-component input or a bad circumradius.
    """
    if not (np.isfinite(circumradius) and circumradius > 0):
        raise ValueError(f"circumradius must be a finite number > 0, got {circumradius}")
    shape = as_single_polygon(polygon)
    centre, extent = polygon_frame(shape)
    c, s = np.cos(rotation), np.sin(rotation)
    matrix = np.array([[c, s], [-s, c]]) * (circumradius / extent)  # row-vector form: xy @ M
    placed = shapely.transform(shape, lambda xy: (xy - centre) @ matrix)
    return orient(placed, sign=1.0)
