"""Fixed shapes the experiments ask for by name (the paper's hook, duck, washer, pin ...).

Each is a family builder called with fixed parameters (or, for the duck and the drill, a fixed
union of primitives), in a fixed upright orientation; only the size depends on the seed.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from shapely.geometry import Polygon
from shapely.geometry.base import BaseGeometry

from cagelearn.shapes.library import as_natural
from cagelearn.shapes.primitives import box, ellipse, union
from cagelearn.shapes.procedural import balloon, clench, cone, hook, lathe, washer
from cagelearn.shapes.record import SIZE_RANGE, ShapeRecord, normalize_polygon


def duck() -> BaseGeometry:
    """Rough duck silhouette facing +x: body, neck, head, beak and a raised tail."""
    return union(
        [
            ellipse((0.0, 0.0), 1.0, 0.55),
            ellipse((0.6, 0.35), 0.3, 0.22, angle=1.2),
            ellipse((0.75, 0.72), 0.36, 0.36),
            ellipse((1.17, 0.66), 0.25, 0.1, angle=-0.15),
            Polygon([(-0.8, 0.15), (-1.25, 0.55), (-0.95, -0.05)]),
        ]
    )


def drill() -> BaseGeometry:
    """Hand (power) drill facing +x: body, chuck, bit, slanted grip, trigger and battery."""
    return union(
        [
            box(-0.9, 0.3, 0.6, 0.9),
            ellipse((-0.9, 0.6), 0.2, 0.3),
            box(0.6, 0.42, 0.95, 0.78),
            box(0.95, 0.54, 1.5, 0.66),
            Polygon([(-0.55, 0.3), (-0.15, 0.3), (-0.3, -0.55), (-0.7, -0.55)]),
            box(-0.15, 0.12, 0.0, 0.3),
            box(-0.85, -0.85, -0.05, -0.55),
        ]
    )


NAMED_SHAPES: dict[str, Callable[[], BaseGeometry]] = {
    "hook": lambda: hook(shaft_length=1.6, width=0.45, sweep=np.radians(210), eye_radius=0.0),
    "disk": lambda: ellipse((0.0, 0.0), 1.0, 1.0, n=128),
    "clench": lambda: clench(
        opening=0.55,
        jaw_width=0.3,
        lower_radius=0.9,
        lower_trim=0.15,
        tip_length=0.3,
        handle_length=0.0,
        handle_width=0.4,
    ),
    "cone": lambda: cone(apex_width=0.12, height=1.6),
    "balloon_animal": lambda: balloon(
        nodes=[
            (0, 0),
            (1.2, 0),
            (1.6, 0.8),
            (2.3, 0.9),
            (1.45, 1.5),
            (-0.05, -0.9),
            (1.25, -0.9),
            (-0.6, 0.7),
        ],
        parents=[0, 1, 2, 2, 0, 1, 0],
        thickness=[0.32, 0.25, 0.25, 0.18, 0.2, 0.2, 0.15],
    ),
    "washer": lambda: washer(sides=0, aspect=1.0, hole=0.5),
    "pin": lambda: lathe(height=2.6, knots=[0.28, 0.4, 0.42, 0.33, 0.2, 0.15, 0.22, 0.12]),
    "hourglass": lambda: lathe(height=2.0, knots=[0.6, 0.45, 0.15, 0.45, 0.6]),
    "duck": duck,
    "drill": drill,
}
"""Builders of the named shapes (unnormalised, upright)."""


def named_shape(name: str, seed: int = 0) -> ShapeRecord:
    """The shape called ``name`` (see ``NAMED_SHAPES``), normalised to a circumradius drawn
    uniformly from ``SIZE_RANGE`` with ``numpy.random.default_rng([seed])``.

    Raises ``ValueError`` listing the known names for an unknown ``name``.
    """
    if name not in NAMED_SHAPES:
        raise ValueError(f"unknown shape name {name!r}; known names: {', '.join(NAMED_SHAPES)}")
    seed = as_natural(seed, "seed")
    size = np.random.default_rng([seed]).uniform(*SIZE_RANGE)
    polygon = normalize_polygon(NAMED_SHAPES[name](), size)
    return ShapeRecord(
        id=f"named-{name}-s{seed}", family="named", source=f"named:{name}", polygon=polygon
    )
