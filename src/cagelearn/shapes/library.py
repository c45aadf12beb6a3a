"""The deterministic object library: object ``i`` of seed ``s`` is a pure function of ``(s, i)``.

Families take turns in the fixed order ``FAMILY_ORDER`` (object ``i`` belongs to family
``FAMILY_ORDER[i % len(FAMILY_ORDER)]``). Each object draws, from
``numpy.random.default_rng([seed, i])``, its circumradius (uniform in ``SIZE_RANGE``), a
rotation (uniform in ``[0, 2 pi)``) and its family parameters; a draw that fails validation or
the plausibility check is redrawn from the same stream, so the result stays deterministic.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
from shapely.geometry import Polygon
from shapely.geometry.base import BaseGeometry

from cagelearn.shapes.glyphs import draw_glyph
from cagelearn.shapes.procedural import FAMILIES, describe_params
from cagelearn.shapes.record import SIZE_RANGE, ShapeRecord, circumradius, normalize_polygon
from cagelearn.validation import check_int

GLYPH_FAMILY = "glyph"
FAMILY_ORDER: tuple[str, ...] = (*FAMILIES, GLYPH_FAMILY)
"""Round-robin order of the families in the library."""

MIN_FILL: float = 0.05
"""Smallest accepted ratio of object area to the area of its circumscribed disk."""

_MAX_ATTEMPTS = 20


def as_natural(value: object, name: str) -> int:
    """``value`` as an ``int`` >= 0; ``ValueError`` naming ``name`` otherwise."""
    return check_int(name, value, 0)


def _draw(family: str, rng: np.random.Generator) -> tuple[BaseGeometry, str]:
    """Unnormalised geometry and source text of one draw of ``family``."""
    if family == GLYPH_FAMILY:
        return draw_glyph(rng)
    geometry, params = FAMILIES[family].draw(rng)
    return geometry, f"procedural:{family}({describe_params(params)})"


def is_plausible(polygon: Polygon) -> bool:
    """True if the normalised ``polygon`` fills at least ``MIN_FILL`` of its circumscribed disk."""
    return polygon.area >= MIN_FILL * np.pi * circumradius(polygon) ** 2


def library_shape(seed: int, index: int) -> ShapeRecord:
    """Object ``index`` of the library of ``seed`` (both integers >= 0)."""
    seed, index = as_natural(seed, "seed"), as_natural(index, "index")
    family = FAMILY_ORDER[index % len(FAMILY_ORDER)]
    rng = np.random.default_rng([seed, index])
    size = rng.uniform(*SIZE_RANGE)
    rotation = rng.uniform(0.0, 2 * np.pi)
    for _ in range(_MAX_ATTEMPTS):
        geometry, source = _draw(family, rng)
        try:
            polygon = normalize_polygon(geometry, size, rotation)
        except ValueError:
            continue
        if is_plausible(polygon):
            return ShapeRecord(
                id=f"{family}-{index:05d}",
                family=family,
                source=f"{source} rotation={rotation:.4f}",
                polygon=polygon,
            )
    raise RuntimeError(
        f"no valid {family} shape in {_MAX_ATTEMPTS} draws (seed={seed}, index={index})"
    )


def iter_library(n: int, seed: int) -> Iterator[ShapeRecord]:
    """Objects ``0 .. n - 1`` of the library of ``seed``, made one at a time as iterated."""
    n, seed = as_natural(n, "n"), as_natural(seed, "seed")
    return (library_shape(seed, index) for index in range(n))


def generate_library(n: int, seed: int) -> list[ShapeRecord]:
    """The first ``n`` objects of the library of ``seed``; a prefix of any longer library."""
    return list(iter_library(n, seed))
