"""The deterministic object library: object ``i`` of seed ``s`` is a pure function of
``(s, i, mesh_fraction, mesh_slice)``.

Object ``i`` is a mesh object (:mod:`cagelearn.shapes.meshes`) when a draw from its own mix
stream ``numpy.random.default_rng([s, i, MIX_STREAM])`` falls under ``mesh_fraction``; the
others keep the families' fixed turns ``FAMILY_ORDER`` (object ``i`` belongs to family
``FAMILY_ORDER[i % len(FAMILY_ORDER)]``), so ``mesh_fraction=0`` gives the procedural and glyph
library alone and any library is a prefix of a longer one. Each object draws, from
``numpy.random.default_rng([seed, i])``, its circumradius (uniform in ``SIZE_RANGE``), a
rotation (uniform in ``[0, 2 pi)``) and its family parameters; a draw that fails validation or
the plausibility check is redrawn from the same stream, so the result stays deterministic.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from functools import cache

import numpy as np
from numpy.typing import NDArray
from shapely.geometry import Polygon
from shapely.geometry.base import BaseGeometry

from cagelearn.shapes.glyphs import draw_glyph
from cagelearn.shapes.meshes import MESH_POOL_SIZE, SLICE_MODES, draw_mesh_outline
from cagelearn.shapes.procedural import FAMILIES, describe_params
from cagelearn.shapes.record import SIZE_RANGE, ShapeRecord, circumradius, normalize_polygon
from cagelearn.validation import check_int

GLYPH_FAMILY = "glyph"
MESH_FAMILY = "mesh"
MIX_STREAM = 0x3E54  # a fixed stream id: whether object i is a mesh is drawn apart from its shape
FAMILY_ORDER: tuple[str, ...] = (*FAMILIES, GLYPH_FAMILY)
"""Round-robin order of the families in the library."""

MIN_FILL: float = 0.05
"""Smallest accepted ratio of object area to the area of its circumscribed disk."""

_MAX_ATTEMPTS = 20


def as_natural(value: object, name: str) -> int:
    """``value`` as an ``int`` >= 0; ``ValueError`` naming ``name`` otherwise."""
    return check_int(name, value, 0)


@dataclass(frozen=True)
class ShapeMix:
    """Which objects the library makes: ``mesh_fraction`` (in [0, 1]) of them are mesh objects
    made by ``mesh_slice`` (one of ``SLICE_MODES``); meshes that give no object are redrawn and
    counted in ``skipped`` by reason (not part of the mix's identity)."""

    mesh_fraction: float = 0.0
    mesh_slice: str = "projection"
    skipped: Counter[str] = field(default_factory=Counter, compare=False, repr=False)

    def __post_init__(self) -> None:
        fraction = self.mesh_fraction
        if isinstance(fraction, bool) or not (
            isinstance(fraction, (int, float)) and 0.0 <= fraction <= 1.0
        ):
            raise ValueError(f"bad mesh_fraction={fraction!r}: must be a number in [0, 1]")
        if self.mesh_slice not in SLICE_MODES:
            raise ValueError(f"bad mesh_slice={self.mesh_slice!r}: choose one of {SLICE_MODES}")

    def family(self, seed: int, index: int) -> str:
        """The family of object ``index`` of the library of ``seed``."""
        draw = np.random.default_rng([seed, index, MIX_STREAM]).random()
        if draw < self.mesh_fraction:
            return MESH_FAMILY
        return FAMILY_ORDER[index % len(FAMILY_ORDER)]


@cache
def _mesh_order(seed: int) -> NDArray[np.int64]:
    """The seeded order in which the library of ``seed`` takes the pool's meshes."""
    return np.random.default_rng([seed, MIX_STREAM]).permutation(MESH_POOL_SIZE)


def _draw(
    family: str, rng: np.random.Generator, mix: ShapeMix, seed: int, index: int
) -> tuple[BaseGeometry, str]:
    """Unnormalised geometry and source text of one draw of ``family`` for object ``index``.

    Mesh object ``index`` takes pool mesh ``_mesh_order(seed)[index % MESH_POOL_SIZE]``, so
    the first ``MESH_POOL_SIZE`` objects of a library never share a mesh (train and test
    objects are different meshes, not other poses of one)."""
    if family == GLYPH_FAMILY:
        return draw_glyph(rng)
    if family == MESH_FAMILY:
        first = int(_mesh_order(seed)[index % MESH_POOL_SIZE])
        return draw_mesh_outline(rng, mix.mesh_slice, skipped=mix.skipped, first_mesh=first)
    geometry, params = FAMILIES[family].draw(rng)
    return geometry, f"procedural:{family}({describe_params(params)})"


def is_plausible(polygon: Polygon) -> bool:
    """True if the normalised ``polygon`` fills at least ``MIN_FILL`` of its circumscribed disk."""
    return polygon.area >= MIN_FILL * np.pi * circumradius(polygon) ** 2


def library_shape(seed: int, index: int, mix: ShapeMix | None = None) -> ShapeRecord:
    """Object ``index`` of the library of ``seed`` (both integers >= 0) under ``mix``
    (default: no mesh objects)."""
    seed, index = as_natural(seed, "seed"), as_natural(index, "index")
    mix = mix or ShapeMix()
    family = mix.family(seed, index)
    rng = np.random.default_rng([seed, index])
    size = rng.uniform(*SIZE_RANGE)
    rotation = rng.uniform(0.0, 2 * np.pi)
    for _ in range(_MAX_ATTEMPTS):
        geometry, source = _draw(family, rng, mix, seed, index)
        try:
            polygon = normalize_polygon(geometry, size, rotation)
        except ValueError:
            continue
        if polygon.is_valid and is_plausible(polygon):
            return ShapeRecord(
                id=f"{family}-{index:05d}",
                family=family,
                source=f"{source} rotation={rotation:.4f}",
                polygon=polygon,
            )
    raise RuntimeError(
        f"no valid {family} shape in {_MAX_ATTEMPTS} draws (seed={seed}, index={index})"
    )


def shape_key(source: str) -> str | None:
    """What two library objects share when they are one shape in other poses or sizes, from a
    record's ``source``: ``"mesh:<file>"`` for a mesh object (any resting pose of that mesh),
    ``"font:<font>:glyph '<c>'"`` for a glyph; None for a procedural shape (its parameters are
    continuous: no two draws coincide)."""
    kind = source.split(":", 1)[0]
    if kind == "mesh":
        return ":".join(source.split(":", 2)[:2])
    if kind == "font":
        return source.rsplit(" rotation=", 1)[0]
    return None


def iter_library(n: int, seed: int, mix: ShapeMix | None = None) -> Iterator[ShapeRecord]:
    """Objects ``0 .. n - 1`` of the library of ``seed`` under ``mix``, made as iterated."""
    n, seed = as_natural(n, "n"), as_natural(seed, "seed")
    mix = mix or ShapeMix()
    return (library_shape(seed, index, mix) for index in range(n))


def generate_library(n: int, seed: int, mix: ShapeMix | None = None) -> list[ShapeRecord]:
    """The first ``n`` objects of the library of ``seed`` under ``mix``; a prefix of any longer
    library of the same seed and mix."""
    return list(iter_library(n, seed, mix))
