"""Letter and digit outlines from fonts bundled with matplotlib (DejaVu, Computer Modern Sans).

Outlines come from ``matplotlib.textpath.TextPath``; the closed contours are combined with the
even-odd rule (symmetric difference), which turns the counters of ``A``, ``B``, ``8`` ... into
holes. Glyphs that fall apart into several pieces (``i``, ``j``, ...) or have hairline necks are
refused.
"""

from __future__ import annotations

import string
from functools import cache, reduce
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import Polygon

from cagelearn.shapes.record import SIZE_RANGE, as_single_polygon, has_neck, normalize_polygon

GLYPH_FONTS: tuple[str, ...] = (
    "DejaVuSans.ttf",
    "DejaVuSans-Bold.ttf",
    "DejaVuSans-Oblique.ttf",
    "DejaVuSans-BoldOblique.ttf",
    "DejaVuSerif.ttf",
    "DejaVuSerif-Bold.ttf",
    "DejaVuSerif-Italic.ttf",
    "DejaVuSerif-BoldItalic.ttf",
    "DejaVuSansMono.ttf",
    "DejaVuSansMono-Bold.ttf",
    "cmss10.ttf",
)
"""Font files (in matplotlib's ``fonts/ttf`` data folder) the glyph family draws from.

The hairline serif fonts (STIX, cmr10) are left out: most of their glyphs fail the neck test.
"""

GLYPH_CHARACTERS: str = string.ascii_uppercase + string.ascii_lowercase + string.digits
"""Characters the glyph family draws from (disconnected or necked ones are skipped)."""

MIN_NECK_WIDTH: float = 0.75
"""Narrowest neck (workspace units) a glyph may have at the smallest size ``SIZE_RANGE[0]``."""

_GLYPH_SIZE = 100.0  # TextPath size: large enough for a fine curve approximation


def font_path(font_file: str) -> Path:
    """Path of ``font_file`` inside matplotlib's bundled ``fonts/ttf`` folder."""
    import matplotlib  # here, not at import: a query needs no glyphs (its import takes ~0.3 s)

    path = Path(matplotlib.get_data_path()) / "fonts" / "ttf" / font_file
    if not path.is_file():
        raise ValueError(f"font_file {font_file!r} is not bundled with matplotlib ({path})")
    return path


@cache
def glyph_polygon(font_file: str, char: str) -> Polygon:
    """Outline of ``char`` in ``font_file`` as one polygon with holes (font units, unnormalised).

    Raises ``ValueError`` if the glyph is empty, has several separate pieces or, scaled to the
    smallest object size, a neck narrower than ``MIN_NECK_WIDTH`` (hairline serifs).
    """
    if len(char) != 1:
        raise ValueError(f"char must be a single character, got {char!r}")
    from matplotlib.font_manager import FontProperties
    from matplotlib.textpath import TextPath

    path = TextPath((0, 0), char, size=_GLYPH_SIZE, prop=FontProperties(fname=font_path(font_file)))
    rings = [Polygon(r) for r in path.to_polygons(closed_only=True) if len(r) >= 4]
    if not rings:
        raise ValueError(f"glyph {char!r} of {font_file} is empty")
    outline = reduce(shapely.symmetric_difference, (shapely.make_valid(r) for r in rings))
    name = f"glyph {char!r} of {font_file}"
    glyph = as_single_polygon(outline, name)
    if has_neck(normalize_polygon(glyph, SIZE_RANGE[0]), MIN_NECK_WIDTH):
        raise ValueError(f"{name} has a neck narrower than {MIN_NECK_WIDTH} units")
    return glyph


_MAX_GLYPH_DRAWS = 100  # about 10 % of the (font, character) pairs are refused


def draw_glyph(rng: np.random.Generator) -> tuple[Polygon, str]:
    """A random connected glyph: ``(outline, source)``; disconnected draws are redrawn."""
    for _ in range(_MAX_GLYPH_DRAWS):
        font_file = GLYPH_FONTS[rng.integers(len(GLYPH_FONTS))]
        char = GLYPH_CHARACTERS[rng.integers(len(GLYPH_CHARACTERS))]
        try:
            return glyph_polygon(font_file, char), f"font:{font_file}:glyph {char!r}"
        except ValueError as error:
            last_error = error
    raise RuntimeError(f"no connected glyph in {_MAX_GLYPH_DRAWS} draws; last: {last_error}")
