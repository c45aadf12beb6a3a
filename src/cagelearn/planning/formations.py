"""Tool formations placed at an object's features: its ends and its concavities.

Uniform PC-band samples put most tools far out in the band (its area grows with the distance),
and rarely put a tool right at the small feature that holds a long thin part: a knob, a hook, a
flange, a notch. Formations place every tool just outside the object at a **feature point**:

* boundary points of the object's disk union, each with its outward normal (the radial
  direction of its disk);
* **ends**: points whose position along the object's principal axis (area-weighted PCA of the
  disk centres) is in the outer ``END_FRACTION`` of its half length at either end;
* **concavities**: points at least ``CONCAVE_DEPTH`` (a fraction of the circumradius) inside
  the convex hull of the boundary.

A formation draws its tool count and kinds like the sampler, then for each tool a feature point
(ends and concavities ``FEATURE_WEIGHT`` times as likely as other boundary points, never the
same point twice), a gap ``U(0, max_gap)`` units, and either lays the tool along the boundary
(theta = tangent + normal noise of ``TURN_NOISE``) or, with probability ``P_RADIAL``, points it
straight out (its near end at the gap). Invalid formations (collisions, outside the workspace)
are dropped by the caller; the draws come from ``rng`` only.

**Enclosures** (:func:`enclosures`) box the object in instead, with no draws: two tools of the
longest kind laid along its principal axis, one on either side, and one tool across each end,
each a fixed gap (:data:`ENCLOSURE_GAPS`) outside the object's extent in that frame. Cages
placed against the object are often too tight for a pose error of a unit; a box with gaps of
1.5-3 units stays a cage when the object moves, and it fits long thin parts, whose feature
cages are the most fragile.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from numpy.typing import NDArray

from cagelearn.geometry import Disks
from cagelearn.moves import normalize_theta
from cagelearn.sampling import MAX_TOOLS, Configurations
from cagelearn.tools import ToolKind

POINTS_PER_DISK = 24
END_FRACTION = 0.2
CONCAVE_DEPTH = 0.05
FEATURE_WEIGHT = 8.0
TURN_NOISE = np.radians(15.0)
P_RADIAL = 0.3


def object_centre(obj: Disks) -> NDArray[np.float64]:
    """``(2,)`` the mean of the disk centres weighted by their areas (the object's origin for
    normalised objects, up to the disks' overlaps)."""
    weights = obj[:, 2] ** 2
    return (obj[:, :2] * weights[:, None]).sum(axis=0) / weights.sum()


@dataclass(frozen=True)
class Features:
    """Boundary points of an object with their outward normals and feature weights.

    Attributes:
        points: ``(P, 2)`` boundary points (units).
        normals: ``(P, 2)`` unit outward normals.
        weights: ``(P,)`` draw probabilities (sum 1).
        n_end, n_concave: how many points are ends and concavities.
    """

    points: NDArray[np.float64]
    normals: NDArray[np.float64]
    weights: NDArray[np.float64]
    n_end: int
    n_concave: int


def principal_axis(obj: Disks) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The object's centre ``(2,)`` (:func:`object_centre`) and the unit vector ``(2,)`` of its
    principal axis (area-weighted PCA of the disk centres), pointing to the side with the larger
    third moment, so that the frame turns with the object."""
    centre = object_centre(obj)
    spread = obj[:, :2] - centre
    weights = obj[:, 2] ** 2
    _, vectors = np.linalg.eigh((spread * weights[:, None]).T @ spread)
    axis = vectors[:, -1]
    if float(weights @ (spread @ axis) ** 3) < 0:
        axis = -axis
    return centre, axis


def features(obj: Disks) -> Features:
    """The feature points of the object ``obj`` (``(N, 3)`` disks); see the module docstring."""
    angles = np.linspace(0.0, 2 * np.pi, POINTS_PER_DISK, endpoint=False)
    unit = np.column_stack([np.cos(angles), np.sin(angles)])
    points = (obj[:, None, :2] + obj[:, None, 2:3] * unit[None]).reshape(-1, 2)
    normals = np.broadcast_to(unit, (len(obj), POINTS_PER_DISK, 2)).reshape(-1, 2)
    inside = np.hypot(points[:, None, 0] - obj[None, :, 0], points[:, None, 1] - obj[None, :, 1])
    owner = np.repeat(np.arange(len(obj)), POINTS_PER_DISK)
    inside[np.arange(len(points)), owner] = np.inf
    on_boundary = np.all(inside >= obj[None, :, 2] - 1e-9, axis=1)
    points, normals = points[on_boundary], normals[on_boundary]

    centre, axis = principal_axis(obj)
    along = (points - centre) @ axis
    half = np.abs(along).max()
    end = np.abs(along) >= (1.0 - END_FRACTION) * half

    radius = float(np.max(np.hypot(*(points - centre).T)))
    hull = shapely.MultiPoint(points).convex_hull.exterior
    depth = shapely.distance(hull, shapely.points(points))
    concave = depth >= CONCAVE_DEPTH * radius

    w = np.where(end | concave, FEATURE_WEIGHT, 1.0)
    return Features(points, normals, w / w.sum(), int(end.sum()), int(concave.sum()))


def formations(obj: Disks, kinds: Sequence[ToolKind], n: int, rng: np.random.Generator,
               n_tools: Sequence[int] = (3, 4), max_gap: float = 1.5,
               found: Features | None = None) -> Configurations:
    """``n`` formations around ``obj`` (module docstring), not yet checked for collisions;
    ``max_gap`` (units) bounds each tool's clearance from its feature point."""
    feats = features(obj) if found is None else found
    counts = rng.choice(np.asarray(n_tools), size=n)
    kind_ids = rng.choice(len(kinds), size=(n, MAX_TOOLS)).astype(np.int8)
    kind_ids[np.arange(MAX_TOOLS)[None, :] >= counts[:, None]] = -1
    poses = np.zeros((n, MAX_TOOLS, 3), dtype=np.float64)
    n_points = len(feats.points)
    for row in range(n):
        anchors = rng.choice(n_points, size=min(int(counts[row]), n_points), replace=False,
                             p=feats.weights)
        for slot, anchor in enumerate(anchors):
            kind = kinds[kind_ids[row, slot]]
            normal = feats.normals[anchor]
            gap = rng.uniform(0.0, max_gap)
            radial = rng.random() < P_RADIAL
            out = (kind.half_extent if radial else kind.diameter / 2) + gap
            theta = np.arctan2(normal[1], normal[0]) + (0.0 if radial else np.pi / 2)
            poses[row, slot, :2] = feats.points[anchor] + out * normal
            poses[row, slot, 2] = theta + rng.normal(0.0, TURN_NOISE)
    return Configurations(kind_ids, normalize_theta(poses.astype(np.float32)))


ENCLOSURE_GAPS: tuple[float, ...] = (1.0, 1.5, 2.0, 2.5, 3.0)
"""Gaps (units) between an enclosure's tools and the object's extent, tried for the end tools
and the side tools independently."""
ENCLOSURE_SHIFTS: tuple[float, ...] = (0.0, 0.25)
"""Offsets of the side tools along the axis, as fractions of the object's half length: both
towards one end, or (staggered) towards opposite ends."""


def enclosures(obj: Disks, kinds: Sequence[ToolKind], n_tools: Sequence[int] = (3, 4)
               ) -> Configurations:
    """Every enclosure of ``obj`` (module docstring): for each end gap and side gap of
    :data:`ENCLOSURE_GAPS`, each kind of the end tools and each side offset of
    :data:`ENCLOSURE_SHIFTS` (staggered or not), four tools in the object's principal frame.
    Empty unless ``n_tools`` allows 4 tools. Not yet checked for collisions (the gaps keep
    them off the object; the workspace may not hold them)."""
    if 4 not in n_tools:
        return Configurations(np.empty((0, MAX_TOOLS), np.int8),
                              np.empty((0, MAX_TOOLS, 3), np.float32))
    centre, axis = principal_axis(obj)
    normal = np.array([-axis[1], axis[0]])
    along, across = (obj[:, :2] - centre) @ axis, (obj[:, :2] - centre) @ normal
    low, high = float((along - obj[:, 2]).min()), float((along + obj[:, 2]).max())
    bottom, top = float((across - obj[:, 2]).min()), float((across + obj[:, 2]).max())
    middle, half = (low + high) / 2, (high - low) / 2
    heading = float(np.arctan2(axis[1], axis[0]))
    side = max(range(len(kinds)), key=lambda k: (kinds[k].length, -k))
    side_r = kinds[side].diameter / 2
    offsets = [(0.0, 0.0)] + [(f, g) for f in ENCLOSURE_SHIFTS if f > 0 for g in (f, -f)]
    rows = []
    for end_gap in ENCLOSURE_GAPS:
        for side_gap in ENCLOSURE_GAPS:
            for end in range(len(kinds)):
                end_r = kinds[end].diameter / 2
                for top_shift, bottom_shift in offsets:
                    rows.append([
                        (end, high + end_gap + end_r, (bottom + top) / 2, np.pi / 2),
                        (end, low - end_gap - end_r, (bottom + top) / 2, np.pi / 2),
                        (side, middle + top_shift * half, top + side_gap + side_r, 0.0),
                        (side, middle + bottom_shift * half, bottom - side_gap - side_r, 0.0),
                    ])
    kind_ids = np.full((len(rows), MAX_TOOLS), -1, dtype=np.int8)
    poses = np.zeros((len(rows), MAX_TOOLS, 3), dtype=np.float64)
    for row, tools in enumerate(rows):
        for slot, (kind, a, b, turn) in enumerate(tools):
            kind_ids[row, slot] = kind
            poses[row, slot, :2] = centre + a * axis + b * normal
            poses[row, slot, 2] = heading + turn
    return Configurations(kind_ids, normalize_theta(poses.astype(np.float32)))
