"""Planar objects for caging: procedural families, font glyphs, mesh silhouettes,
named shapes and imports.

Every object is a :class:`ShapeRecord` holding one normalised shapely ``Polygon`` (holes
allowed) in workspace units: centroid at the origin, circumradius in ``SIZE_RANGE``.
"""

from cagelearn.shapes.io import shape_from_image, shape_from_polygon
from cagelearn.shapes.library import (
    FAMILY_ORDER,
    MESH_FAMILY,
    ShapeMix,
    generate_library,
    iter_library,
    library_shape,
    shape_key,
)
from cagelearn.shapes.named import NAMED_SHAPES, named_shape
from cagelearn.shapes.record import (
    DEFAULT_CIRCUMRADIUS,
    SIZE_RANGE,
    ShapeRecord,
    as_single_polygon,
    circumradius,
    normalize_polygon,
)

__all__ = [
    "DEFAULT_CIRCUMRADIUS",
    "FAMILY_ORDER",
    "MESH_FAMILY",
    "NAMED_SHAPES",
    "SIZE_RANGE",
    "ShapeMix",
    "ShapeRecord",
    "as_single_polygon",
    "circumradius",
    "generate_library",
    "iter_library",
    "library_shape",
    "named_shape",
    "normalize_polygon",
    "shape_from_image",
    "shape_from_polygon",
    "shape_key",
]
