"""``python -m benchmarks.make_real_shapes [--out data/real_shapes]``: held-out real objects.

Writes one silhouette PNG per object (dark object on white, 400 x 400 px) and a
``manifest.json``: everyday graspable things drawn with OpenCV primitives from hand-written
coordinates, and a few glyphs of scripts the training mix never uses (Greek, Cyrillic, Hebrew,
math) from fonts bundled with matplotlib. None of them comes from the procedural families or the
named shapes. Deterministic: no randomness in the drawings, fixed seeds in the checks.

Every PNG is checked through the project's own import: ``shape_from_image`` must give one piece,
with no neck narrower than ``MIN_NECK_FRACTION`` of its size and a solidity (area / convex hull
area) of at most ``MAX_SOLIDITY``; ``approximate_by_disks`` (100 disks) must give
``a_e < MAX_A_E``; PC-band sampling of ``N_BAND_CHECK`` configurations must succeed. Objects that
fail are deleted and listed, and the command exits with status 1. A gallery of the objects with
their disks and one PC-band configuration each goes to ``--gallery``.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import shapely
from numpy.typing import NDArray

from cagelearn.disks import approximate_by_disks
from cagelearn.sampling import sample_configurations
from cagelearn.shapes import ShapeRecord, shape_from_image
from cagelearn.shapes.glyphs import glyph_polygon
from cagelearn.shapes.record import has_neck
from cagelearn.tools import default_tool_kinds

SIZE = 400
"""Side of the output images, pixels."""

SUPERSAMPLE = 4
"""Drawings are made at ``SUPERSAMPLE`` times the output size, then area-averaged down."""

MARGIN = 20
"""Free border (output pixels) around glyphs."""

MAX_A_E = 0.08
MIN_NECK_FRACTION = 0.03
MAX_SOLIDITY = 0.95
N_BAND_CHECK = 200
GALLERY_HALF = 22.0
"""Half side (workspace units) of each gallery panel: the object is 11 units in circumradius."""

Point = tuple[float, float]
Points = Sequence[Point]


# --------------------------------------------------------------------------- drawing primitives


def _px(points: Points | NDArray[np.float64]) -> NDArray[np.int32]:
    """Supersampled integer pixel coordinates ``(n, 1, 2)`` of output-pixel points ``(n, 2)``."""
    xy = np.asarray(points, dtype=np.float64).reshape(-1, 2) * SUPERSAMPLE
    return np.round(xy).astype(np.int32).reshape(-1, 1, 2)


def arc(centre: Point, radii: Point, a0: float, a1: float, n: int = 64) -> NDArray[np.float64]:
    """Points ``(n, 2)`` on an axis-aligned elliptic arc from ``a0`` to ``a1`` degrees (image
    frame: 0 = +x, 90 = down)."""
    t = np.radians(np.linspace(a0, a1, n))
    return np.column_stack([centre[0] + radii[0] * np.cos(t), centre[1] + radii[1] * np.sin(t)])


def bezier(p0: Point, p1: Point, p2: Point, n: int = 40) -> NDArray[np.float64]:
    """Points ``(n, 2)`` on the quadratic Bezier curve with control points ``p0, p1, p2``."""
    t = np.linspace(0.0, 1.0, n)[:, None]
    return (1 - t) ** 2 * np.asarray(p0) + 2 * t * (1 - t) * np.asarray(p1) + t**2 * np.asarray(p2)


class Sketch:
    """Binary supersampled canvas; coordinates are output pixels, x right, y down.

    Every method paints the object (255) or, with ``erase=True``, the background (0).
    """

    def __init__(self, size: int = SIZE) -> None:
        self.mask = np.zeros((size * SUPERSAMPLE, size * SUPERSAMPLE), dtype=np.uint8)

    @staticmethod
    def _value(erase: bool) -> int:
        return 0 if erase else 255

    def poly(self, points: Points | NDArray[np.float64], erase: bool = False) -> None:
        """Fill the polygon ``points``."""
        cv2.fillPoly(self.mask, [_px(points)], self._value(erase), cv2.LINE_8)

    def disk(self, centre: Point, radius: float, erase: bool = False) -> None:
        """Fill a disk."""
        (cx, cy), r = _px([centre])[0, 0], round(radius * SUPERSAMPLE)
        cv2.circle(self.mask, (int(cx), int(cy)), r, self._value(erase), -1, cv2.LINE_8)

    def ellipse(
        self, centre: Point, axes: Point, angle: float = 0.0, erase: bool = False
    ) -> None:
        """Fill an ellipse with half-axes ``axes`` turned by ``angle`` degrees (clockwise)."""
        (cx, cy) = _px([centre])[0, 0]
        size = (round(axes[0] * SUPERSAMPLE), round(axes[1] * SUPERSAMPLE))
        cv2.ellipse(
            self.mask, (int(cx), int(cy)), size, angle, 0, 360, self._value(erase), -1, cv2.LINE_8
        )

    def stroke(
        self,
        points: Points | NDArray[np.float64],
        width: float,
        closed: bool = False,
        erase: bool = False,
    ) -> None:
        """Thick polyline through ``points`` with round caps and joins."""
        xy = np.asarray(points, dtype=np.float64)
        thickness = max(1, round(width * SUPERSAMPLE))
        cv2.polylines(self.mask, [_px(xy)], closed, self._value(erase), thickness, cv2.LINE_8)
        for p in xy:
            self.disk((p[0], p[1]), width / 2, erase)

    def tube(
        self, centreline: NDArray[np.float64], widths: NDArray[np.float64], erase: bool = False
    ) -> None:
        """Fill the band of varying ``widths`` ``(n,)`` around the polyline ``centreline``."""
        tangent = np.gradient(centreline, axis=0)
        tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
        normal = np.column_stack([-tangent[:, 1], tangent[:, 0]]) * (widths[:, None] / 2)
        self.poly(np.vstack([centreline + normal, (centreline - normal)[::-1]]), erase)

    def rounded_rect(
        self, x0: float, y0: float, x1: float, y1: float, r: float, erase: bool = False
    ) -> None:
        """Fill the rectangle ``[x0, x1] x [y0, y1]`` with corners rounded by ``r``."""
        self.poly([(x0 + r, y0), (x1 - r, y0), (x1 - r, y1), (x0 + r, y1)], erase)
        self.poly([(x0, y0 + r), (x1, y0 + r), (x1, y1 - r), (x0, y1 - r)], erase)
        for cx, cy in ((x0 + r, y0 + r), (x1 - r, y0 + r), (x1 - r, y1 - r), (x0 + r, y1 - r)):
            self.disk((cx, cy), r, erase)

    def ring(self, centre: Point, outer: Point, inner: Point, angle: float = 0.0) -> None:
        """Elliptic ring: the ``outer`` ellipse with the ``inner`` one erased."""
        self.ellipse(centre, outer, angle)
        self.ellipse(centre, inner, angle, erase=True)

    def image(self) -> NDArray[np.uint8]:
        """Output image ``(SIZE, SIZE)``: dark object on a white background, anti-aliased."""
        small = cv2.resize(
            self.mask, (self.mask.shape[1] // SUPERSAMPLE, self.mask.shape[0] // SUPERSAMPLE),
            interpolation=cv2.INTER_AREA,
        )
        return (255 - small).astype(np.uint8)


def mirrored(half: Points, axis_x: float = 200.0) -> NDArray[np.float64]:
    """A closed outline from its right ``half`` (top to bottom) mirrored about ``x = axis_x``."""
    right = np.asarray(half, dtype=np.float64)
    left = right[::-1].copy()
    left[:, 0] = 2 * axis_x - left[:, 0]
    return np.vstack([right, left])


# --------------------------------------------------------------------------- the drawings


def scissors(s: Sketch) -> None:
    """Closed scissors, blades up, two finger rings."""
    s.poly([(177, 205), (195, 28), (204, 24), (223, 205)])
    s.disk((200, 205), 18)
    s.stroke([(196, 212), (150, 272)], 22)
    s.stroke([(204, 212), (252, 272)], 22)
    s.ring((138, 318), (52, 40), (35, 23), angle=-20)
    s.ring((264, 318), (56, 42), (39, 25), angle=20)


def mug(s: Sketch) -> None:
    """Coffee mug, handle on the right."""
    s.ring((272, 205), (82, 78), (50, 46))
    s.rounded_rect(70, 85, 272, 345, 28)
    s.rounded_rect(62, 72, 280, 96, 8)


def wrench(s: Sketch) -> None:
    """Double open-end wrench, diagonal, jaws angled 15 degrees off the shaft."""
    s.stroke([(110, 290), (290, 110)], 34)
    for centre, radius, slot, heading in (((298, 102), 56, 46, -60.0), ((102, 298), 46, 36, 120.0)):
        s.disk(centre, radius)
        t = np.radians(heading)
        tip = (centre[0] + 90 * np.cos(t), centre[1] + 90 * np.sin(t))
        base = (centre[0] + 6 * np.cos(t), centre[1] + 6 * np.sin(t))
        s.stroke([base, tip], slot, erase=True)


def hammer(s: Sketch) -> None:
    """Claw hammer, side view: handle, striking face on the left, curved claw on the right."""
    s.poly([(186, 60), (214, 60), (222, 380), (178, 380)])
    s.disk((200, 378), 22)
    s.rounded_rect(72, 32, 150, 108, 6)
    s.poly([(145, 48), (235, 48), (235, 92), (145, 92)])
    s.tube(bezier((226, 70), (305, 52), (350, 122)), np.linspace(44, 12, 40))


def spoon(s: Sketch) -> None:
    """Table spoon, bowl up."""
    s.ellipse((200, 100), (58, 82))
    s.poly([(191, 160), (209, 160), (220, 355), (180, 355)])
    s.disk((200, 356), 20)


def fork(s: Sketch) -> None:
    """Dinner fork with four tines."""
    for k in range(4):
        x0 = 148 + 28 * k
        s.rounded_rect(x0, 22, x0 + 17, 140, 8)
    s.poly([(148, 120), (252, 120), (252, 150), (212, 205), (188, 205), (148, 150)])
    s.poly([(190, 200), (210, 200), (221, 358), (179, 358)])
    s.disk((200, 360), 21)


def spatula(s: Sketch) -> None:
    """Slotted kitchen turner."""
    s.rounded_rect(125, 22, 275, 178, 18)
    for x in (163, 200, 237):
        s.stroke([(x, 50), (x, 145)], 15, erase=True)
    s.poly([(182, 172), (218, 172), (209, 235), (191, 235)])
    s.stroke([(200, 232), (200, 372)], 34)


def ladle(s: Sketch) -> None:
    """Soup ladle, side view: deep bowl, long handle ending in a hook."""
    s.poly(arc((140, 280), (82, 78), 0, 180))
    s.rounded_rect(52, 270, 228, 290, 8)
    s.stroke([(212, 278), (300, 72)], 22)
    s.stroke(arc((268, 72), (32, 32), 0, -180, 24), 20)
    s.stroke([(236, 72), (236, 92)], 20)


def pliers(s: Sketch) -> None:
    """Combination pliers, jaws up, handles spread."""
    s.poly([(168, 178), (188, 34), (212, 34), (232, 178)])
    s.disk((200, 182), 33)
    for side in (-1, 1):
        handle = bezier((200 + 10 * side, 200), (200 + 30 * side, 270), (200 + 66 * side, 372))
        s.tube(handle, np.interp(np.linspace(0, 1, 40), [0, 0.4, 1], [30, 26, 38]))
        s.disk((200 + 66 * side, 372), 19)


def teapot(s: Sketch) -> None:
    """Teapot: body, lid and knob, spout on the left, ring handle on the right."""
    s.ring((315, 232), (62, 72), (38, 48))
    s.ellipse((200, 240), (112, 92))
    s.ellipse((200, 150), (62, 22))
    s.disk((200, 124), 15)
    s.tube(bezier((128, 250), (70, 230), (34, 128)), np.linspace(64, 20, 40))
    s.rounded_rect(128, 316, 272, 342, 8)


def banana(s: Sketch) -> None:
    """Banana: curved, tapered body with a stalk."""
    line = arc((200, 50), (195, 200), 145, 35, 80)
    t = np.linspace(0, 1, len(line))
    s.tube(line, 16 + 60 * np.sin(np.pi * t) ** 0.8)
    s.stroke([line[-1], (line[-1][0] + 12, line[-1][1] - 20)], 14)
    s.disk((line[0][0], line[0][1]), 9)


def jug(s: Sketch) -> None:
    """Detergent jug: body, spout and cap on the left, hollow carrying handle on the right."""
    s.rounded_rect(70, 120, 330, 380, 30)
    s.poly([(70, 150), (130, 90), (210, 90), (330, 150)])
    s.rounded_rect(100, 40, 160, 110, 8)
    s.rounded_rect(94, 30, 166, 56, 6)
    s.rounded_rect(190, 40, 330, 200, 36)
    s.rounded_rect(222, 72, 300, 150, 16, erase=True)


def padlock(s: Sketch) -> None:
    """Padlock: body with a keyhole, closed shackle."""
    s.stroke(np.vstack([[(130, 205)], arc((200, 150), (70, 105), 180, 360), [(270, 205)]]), 32)
    s.rounded_rect(95, 185, 305, 375, 26)
    s.disk((200, 260), 17, erase=True)
    s.poly([(193, 265), (207, 265), (212, 318), (188, 318)], erase=True)


def horseshoe(s: Sketch) -> None:
    """Horseshoe, open end down, with heel calkins."""
    line = arc((200, 195), (128, 138), 118, 422, 120)
    s.tube(line, np.full(len(line), 54.0))
    for end in (line[0], line[-1]):
        s.rounded_rect(end[0] - 30, end[1] - 6, end[0] + 30, end[1] + 24, 8)


def hanger(s: Sketch) -> None:
    """Wire clothes hanger with a hook."""
    s.stroke([(40, 292), (200, 170), (360, 292)], 22, closed=True)
    s.stroke([(200, 172), (200, 105)], 20)
    s.stroke(arc((228, 105), (28, 30), 180, 405, 48), 20)


def carabiner(s: Sketch) -> None:
    """Carabiner with its gate pushed open."""
    s.stroke(np.vstack([arc((190, 305), (62, 62), 180, 0, 40), [(252, 300), (283, 112)],
                        arc((205, 112), (78, 72), 0, -180, 48), [(127, 112), (127, 140)]]), 30)
    s.stroke([(128, 300), (168, 190)], 16)


def umbrella(s: Sketch) -> None:
    """Closed umbrella: furled canopy, shaft and J handle."""
    y = np.linspace(22, 262, 60)
    widths = np.interp(y, [22, 50, 205, 238, 262], [8, 14, 60, 56, 26])
    s.tube(np.column_stack([np.full_like(y, 200), y]), widths)
    s.rounded_rect(186, 255, 214, 272, 5)
    s.stroke([(200, 270), (200, 318)], 16)
    s.stroke(np.vstack([arc((240, 318), (40, 44), 180, 0, 40), [(280, 300)]]), 26)


def headphones(s: Sketch) -> None:
    """Over-ear headphones: headband and two ear cups."""
    s.stroke(arc((200, 215), (132, 150), 180, 360), 28)
    s.rounded_rect(40, 200, 108, 330, 26)
    s.rounded_rect(292, 200, 360, 330, 26)


def wine_glass(s: Sketch) -> None:
    """Wine glass: bowl, stem and foot."""
    s.poly(np.vstack([arc((200, 60), (92, 150), 0, 180)]))
    s.poly([(191, 200), (209, 200), (211, 345), (189, 345)])
    s.ellipse((200, 352), (92, 18))


def frying_pan(s: Sketch) -> None:
    """Frying pan seen from above, long handle on the right."""
    s.disk((145, 215), 118)
    s.poly([(245, 200), (262, 196), (385, 190), (385, 232), (262, 228), (245, 228)])
    s.disk((383, 211), 21)
    s.stroke([(352, 211), (372, 211)], 14, erase=True)


def boot(s: Sketch) -> None:
    """Boot, toe to the right, with a heel."""
    s.poly([(118, 28), (238, 28), (244, 215), (300, 246), (350, 268), (372, 300), (372, 340),
            (176, 340), (172, 372), (104, 372), (104, 300)])
    s.rounded_rect(112, 18, 244, 42, 6)


def guitar(s: Sketch) -> None:
    """Acoustic guitar: body with sound hole, neck, headstock."""
    s.disk((200, 300), 88)
    s.disk((200, 192), 66)
    s.poly([(136, 205), (264, 205), (284, 290), (116, 290)])
    s.disk((200, 232), 24, erase=True)
    s.poly([(189, 40), (211, 40), (211, 140), (189, 140)])
    s.rounded_rect(180, 4, 220, 52, 8)
    s.rounded_rect(168, 340, 232, 352, 4, erase=True)


def bone(s: Sketch) -> None:
    """Dog bone, tilted."""
    s.stroke([(95, 255), (305, 145)], 48)
    for c in ((66, 236), (102, 292), (298, 108), (334, 164)):
        s.disk(c, 38)


def crescent_moon(s: Sketch) -> None:
    """Crescent moon, horns to the right."""
    s.disk((200, 200), 175)
    s.disk((275, 170), 148, erase=True)


def apple(s: Sketch) -> None:
    """Apple with stalk and leaf."""
    s.disk((158, 235), 112)
    s.disk((242, 235), 112)
    s.ellipse((200, 128), (36, 24), erase=True)
    s.ellipse((200, 350), (22, 8), erase=True)
    s.stroke([(199, 165), (212, 50)], 14)
    s.ellipse((244, 76), (44, 17), angle=-25)


def pear(s: Sketch) -> None:
    """Pear with a stalk."""
    s.disk((200, 282), 102)
    s.disk((200, 148), 58)
    s.poly([(143, 158), (257, 158), (296, 258), (104, 258)])
    s.stroke([(200, 96), (214, 30)], 14)


def tennis_racket(s: Sketch) -> None:
    """Tennis racket frame (no strings): head, open throat, grip."""
    s.ring((200, 128), (108, 122), (86, 100))
    s.stroke([(150, 226), (200, 300)], 20)
    s.stroke([(250, 226), (200, 300)], 20)
    s.stroke([(200, 295), (200, 385)], 30)


def hand(s: Sketch) -> None:
    """Open right hand, palm view, fingers spread."""
    s.rounded_rect(130, 195, 292, 350, 44)
    s.poly([(160, 330), (270, 330), (262, 395), (168, 395)])
    s.stroke([(160, 215), (132, 76)], 40)
    s.stroke([(205, 205), (207, 44)], 42)
    s.stroke([(250, 210), (276, 66)], 40)
    s.stroke([(284, 240), (336, 132)], 36)
    s.stroke([(150, 300), (66, 214)], 44)


def fish(s: Sketch) -> None:
    """Fish facing left: body, forked tail, fins."""
    s.ellipse((180, 200), (132, 72))
    s.poly([(285, 200), (382, 122), (352, 200), (382, 278)])
    s.poly([(130, 140), (200, 84), (250, 142)])
    s.poly([(160, 262), (196, 306), (222, 264)])


def maple_leaf(s: Sketch) -> None:
    """Maple leaf with a stalk."""
    right = [(200, 22), (222, 70), (246, 60), (238, 148), (286, 96), (298, 122), (346, 112),
             (330, 164), (362, 180), (284, 244), (296, 270), (210, 258)]
    s.poly(mirrored(right))
    s.stroke([(200, 250), (206, 382)], 14)


def spectacles(s: Sketch) -> None:
    """Spectacles, front view: two rims, bridge and hinges."""
    s.ring((118, 210), (82, 64), (64, 47))
    s.ring((282, 210), (82, 64), (64, 47))
    s.stroke(arc((200, 200), (30, 22), 200, 340, 24), 16)
    s.stroke([(40, 192), (18, 182)], 16)
    s.stroke([(360, 192), (382, 182)], 16)


def anchor(s: Sketch) -> None:
    """Ship's anchor: ring, stock, shank, curved arms with flukes."""
    s.ring((200, 50), (32, 32), (16, 16))
    s.stroke([(200, 80), (200, 345)], 28)
    s.stroke([(138, 122), (262, 122)], 22)
    s.stroke(arc((200, 220), (130, 130), 25, 155), 26)
    for a, sign in ((25.0, 1.0), (155.0, -1.0)):
        t = np.radians(a)
        end = np.array([200 + 130 * np.cos(t), 220 + 130 * np.sin(t)])
        normal = np.array([np.cos(t), np.sin(t)])
        tangent = sign * np.array([np.sin(t), -np.cos(t)])  # along the arm, away from the crown
        s.poly([end + 52 * tangent, end + 28 * normal - 8 * tangent,
                end - 28 * normal - 8 * tangent])


@dataclass(frozen=True)
class Drawing:
    """One hand-drawn object."""

    id: str
    draw: Callable[[Sketch], None]

    @property
    def description(self) -> str:
        return (self.draw.__doc__ or "").strip()


DRAWINGS: tuple[Drawing, ...] = tuple(
    Drawing(f.__name__, f)
    for f in (
        scissors, mug, wrench, hammer, spoon, fork, spatula, ladle, pliers, teapot, banana, jug,
        padlock, horseshoe, hanger, carabiner, umbrella, headphones, wine_glass, frying_pan, boot,
        guitar, bone, crescent_moon, apple, pear, tennis_racket, hand, fish, maple_leaf,
        spectacles, anchor,
    )
)


# --------------------------------------------------------------------------- glyphs


@dataclass(frozen=True)
class Glyph:
    """One character of a font bundled with matplotlib."""

    id: str
    char: str
    font_file: str
    description: str


GLYPHS: tuple[Glyph, ...] = (
    Glyph("glyph_omega", "Ω", "DejaVuSerif-Bold.ttf", "Greek capital omega (U+03A9)"),
    Glyph("glyph_lambda", "λ", "DejaVuSans-Bold.ttf", "Greek small lambda (U+03BB)"),
    Glyph("glyph_zhe", "Ж", "DejaVuSans-Bold.ttf", "Cyrillic capital zhe (U+0416)"),
    Glyph("glyph_alef", "א", "DejaVuSans-Bold.ttf", "Hebrew letter alef (U+05D0)"),
    Glyph("glyph_partial", "∂", "STIXGeneralBol.ttf", "partial differential sign (U+2202)"),
    Glyph("glyph_integral", "∫", "DejaVuSerif-Bold.ttf", "integral sign (U+222B)"),
)


def draw_glyph(glyph: Glyph) -> NDArray[np.uint8]:
    """Silhouette image of ``glyph``, scaled to fill the canvas inside ``MARGIN``."""
    polygon = glyph_polygon(glyph.font_file, glyph.char)
    x0, y0, x1, y1 = polygon.bounds
    scale = (SIZE - 2 * MARGIN) / max(x1 - x0, y1 - y0)

    def to_image(ring: shapely.LinearRing) -> NDArray[np.float64]:
        xy = shapely.get_coordinates(ring)
        return np.column_stack([SIZE / 2 + (xy[:, 0] - (x0 + x1) / 2) * scale,
                                SIZE / 2 - (xy[:, 1] - (y0 + y1) / 2) * scale])

    s = Sketch()
    s.poly(to_image(polygon.exterior))
    for hole in polygon.interiors:
        s.poly(to_image(hole), erase=True)
    return s.image()


# --------------------------------------------------------------------------- checks and output


@dataclass(frozen=True)
class CheckResult:
    """What the project's import makes of one PNG."""

    id: str
    n_disks: int
    a_e: float
    solidity: float
    holes: int
    record: ShapeRecord
    disks: NDArray[np.float64]
    tool_disks: NDArray[np.float64]


def check_png(object_id: str, path: Path) -> CheckResult:
    """Import ``path`` as the project does and check it; raises ``ValueError`` on failure."""
    rec = shape_from_image(path)
    polygon = rec.polygon
    x0, y0, x1, y1 = polygon.bounds
    if has_neck(polygon, MIN_NECK_FRACTION * max(x1 - x0, y1 - y0)):
        raise ValueError(f"neck narrower than {MIN_NECK_FRACTION:.0%} of the object's size")
    solidity = polygon.area / polygon.convex_hull.area
    if solidity > MAX_SOLIDITY:
        raise ValueError(f"nearly convex: solidity {solidity:.3f} > {MAX_SOLIDITY}")
    approx = approximate_by_disks(polygon, max_disks=100)
    if approx.a_e >= MAX_A_E:
        raise ValueError(f"a_e {approx.a_e:.3f} >= {MAX_A_E}")
    kinds = default_tool_kinds()
    cfg = sample_configurations(approx.disks, N_BAND_CHECK, mode="band", kinds=kinds,
                                rng=np.random.default_rng(0), a_e=approx.a_e)
    return CheckResult(object_id, len(approx.disks), approx.a_e, solidity,
                       len(polygon.interiors), rec, approx.disks, cfg.tool_disks(0, kinds))


def write_png(path: Path, image: NDArray[np.uint8]) -> None:
    """Write a grayscale PNG at maximum compression."""
    if not cv2.imwrite(str(path), image, [cv2.IMWRITE_PNG_COMPRESSION, 9]):
        raise OSError(f"cannot write {path}")


def make_images(out: Path) -> list[dict[str, str]]:
    """Draw every object into ``out``; manifest entries in drawing order."""
    out.mkdir(parents=True, exist_ok=True)
    entries = []
    for d in DRAWINGS:
        sketch = Sketch()
        d.draw(sketch)
        write_png(out / f"{d.id}.png", sketch.image())
        entries.append({"id": d.id, "file": f"{d.id}.png", "kind": "drawing",
                        "description": d.description,
                        "source": f"hand-written OpenCV drawing: benchmarks/make_real_shapes.py:"
                                  f"{d.id}"})
    for g in GLYPHS:
        write_png(out / f"{g.id}.png", draw_glyph(g))
        entries.append({"id": g.id, "file": f"{g.id}.png", "kind": "glyph",
                        "description": f"{g.char} {g.description}, {Path(g.font_file).stem}",
                        "source": f"font:{g.font_file}:U+{ord(g.char):04X} (bundled with "
                                  f"matplotlib)"})
    return entries


def make_gallery(results: Sequence[CheckResult], out: Path, per_row: int = 7) -> Path:
    """Grid of the objects: outline (red), disks (blue), one PC-band configuration (green)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from cagelearn.plotting.io import save_figure
    from cagelearn.plotting.scene import draw_scene

    rows = int(np.ceil(len(results) / per_row))
    fig, axes = plt.subplots(rows, per_row, figsize=(per_row * 1.9, rows * 2.0))
    for ax in np.atleast_1d(axes).flat:
        ax.axis("off")
    for ax, r in zip(np.atleast_1d(axes).flat, results, strict=False):
        ax.axis("on")
        draw_scene(ax, r.disks, r.tool_disks, polygon=r.record.polygon,
                   title=f"{r.id}  a_e={r.a_e:.3f}", half=GALLERY_HALF)
    return save_figure(fig, out, dpi=110, pad=0.3)


def markdown_table(results: Sequence[CheckResult], entries: Sequence[dict[str, str]]) -> str:
    """The object table as Markdown."""
    by_id = {e["id"]: e for e in entries}
    lines = ["| id | kind | n_disks | a_e | solidity | holes | description |",
             "|---|---|---:|---:|---:|---:|---|"]
    for r in results:
        e = by_id[r.id]
        lines.append(f"| {r.id} | {e['kind']} | {r.n_disks} | {r.a_e:.4f} | {r.solidity:.3f} "
                     f"| {r.holes} | {e['description']} |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("data/real_shapes"))
    parser.add_argument("--gallery", type=Path,
                        default=Path("docs/results/real_shapes_gallery.png"))
    parser.add_argument("--no-gallery", action="store_true")
    args = parser.parse_args(argv)

    entries = make_images(args.out)
    results: list[CheckResult] = []
    failed: list[str] = []
    for e in entries:
        try:
            results.append(check_png(e["id"], args.out / e["file"]))
        except ValueError as error:
            failed.append(f"{e['id']}: {error}")
            (args.out / e["file"]).unlink()
    kept = [e for e in entries if e["id"] in {r.id for r in results}]
    (args.out / "manifest.json").write_text(json.dumps({"objects": kept}, indent=2,
                                                       ensure_ascii=False) + "\n")
    print(markdown_table(results, kept))
    if not args.no_gallery:
        print(f"gallery: {make_gallery(results, args.gallery)}")
    if failed:
        print("FAILED (dropped):\n  " + "\n  ".join(failed), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
