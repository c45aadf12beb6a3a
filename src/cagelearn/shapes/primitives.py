"""Geometric building blocks for the procedural families (unitless; normalised afterwards).

Point arrays have shape ``(n, 2)``; angles are radians counter-clockwise.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray
from shapely.geometry import LineString, Polygon, box
from shapely.geometry.base import BaseGeometry

CIRCLE_VERTICES: int = 64
"""Vertices of a full circle or ellipse outline."""

BUFFER_QUAD_SEGS: int = 8
"""Segments per quarter circle in round stroke caps and joins."""

__all__ = [
    "annulus",
    "arc",
    "box",
    "ellipse",
    "polar_polygon",
    "regular_polygon",
    "stroke",
    "union",
]


def polar_polygon(radii: ArrayLike, phase: float = 0.0) -> Polygon:
    """Star-shaped polygon: vertex ``k`` at angle ``phase + 2 pi k / n``, radius ``radii[k]``.

    With all radii > 0 the outline is simple (angles strictly increase).
    """
    r = np.asarray(radii, dtype=np.float64)
    t = phase + np.linspace(0.0, 2 * np.pi, r.size, endpoint=False)
    return Polygon(np.column_stack([r * np.cos(t), r * np.sin(t)]))


def ellipse(
    center: ArrayLike, a: float, b: float, angle: float = 0.0, n: int = CIRCLE_VERTICES
) -> Polygon:
    """Ellipse with semi-axes ``a`` (along direction ``angle``) and ``b`` about ``center``."""
    t = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    local = np.column_stack([a * np.cos(t), b * np.sin(t)])
    c, s = np.cos(angle), np.sin(angle)
    return Polygon(local @ np.array([[c, s], [-s, c]]) + np.asarray(center, dtype=np.float64))


def annulus(center: ArrayLike, inner: float, outer: float, n: int = CIRCLE_VERTICES) -> Polygon:
    """Ring about ``center`` between radii ``inner`` and ``outer`` (0 < inner < outer)."""
    return Polygon(
        ellipse(center, outer, outer, n=n).exterior.coords,
        [ellipse(center, inner, inner, n=n).exterior.coords],
    )


def regular_polygon(
    n_sides: int, radius: float, center: ArrayLike = (0.0, 0.0), phase: float = 0.0
) -> Polygon:
    """Regular ``n_sides``-gon with circumradius ``radius``, first vertex at angle ``phase``."""
    t = phase + np.linspace(0.0, 2 * np.pi, n_sides, endpoint=False)
    xy = radius * np.column_stack([np.cos(t), np.sin(t)])
    return Polygon(xy + np.asarray(center, dtype=np.float64))


def arc(
    center: ArrayLike, radius: float, start: float, stop: float, n: int | None = None
) -> NDArray[np.float64]:
    """Points ``(n, 2)`` on a circular arc from angle ``start`` to ``stop`` (either direction).

    ``n`` defaults to the share of ``CIRCLE_VERTICES`` the arc spans (at least 2).
    """
    if n is None:
        n = max(2, round(abs(stop - start) / (2 * np.pi) * CIRCLE_VERTICES) + 1)
    t = np.linspace(start, stop, n)
    return np.column_stack([radius * np.cos(t), radius * np.sin(t)]) + np.asarray(center)


def stroke(points: ArrayLike, width: float, round_caps: bool = True) -> Polygon:
    """A pen stroke of ``width`` along the polyline ``points`` ``(n, 2)`` (round joins)."""
    cap = "round" if round_caps else "flat"
    return LineString(np.asarray(points, dtype=np.float64)).buffer(
        width / 2, quad_segs=BUFFER_QUAD_SEGS, cap_style=cap
    )


def union(parts: Iterable[BaseGeometry]) -> BaseGeometry:
    """Union of the ``parts`` (a valid geometry; several pieces if they do not touch)."""
    return shapely.union_all(list(parts))
