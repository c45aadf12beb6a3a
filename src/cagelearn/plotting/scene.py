"""Draw objects, their disk approximations and caging tools on a matplotlib axis."""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import PatchCollection
from matplotlib.patches import Circle
from matplotlib.patches import Polygon as PolygonPatch
from shapely.geometry import Polygon

from cagelearn.geometry import WORKSPACE_HALF, Disks

OBJECT_COLOUR = "#1f5fbf"
SHAPE_COLOUR = "#d62728"
TOOL_COLOUR = "#2ca02c"


def draw_disks(ax: Axes, disks: Disks, colour: str, alpha: float = 0.6) -> None:
    """Fill each disk ``(x, y, r)`` of ``disks`` on ``ax``."""
    patches = [Circle((x, y), r) for x, y, r in np.asarray(disks)]
    ax.add_collection(PatchCollection(patches, facecolor=colour, edgecolor="none", alpha=alpha))


def draw_polygon_outline(ax: Axes, polygon: Polygon, colour: str = SHAPE_COLOUR) -> None:
    """Outline the exterior and holes of ``polygon``."""
    for ring in [polygon.exterior, *polygon.interiors]:
        ax.add_patch(PolygonPatch(np.asarray(ring.coords), closed=True, fill=False,
                                  edgecolor=colour, linewidth=0.8))


def draw_scene(
    ax: Axes,
    object_disks: Disks,
    tool_disks: Disks | None = None,
    polygon: Polygon | None = None,
    title: str | None = None,
    half: float = WORKSPACE_HALF,
) -> None:
    """Object disks (blue), optional original outline (red) and tools (green) in the workspace."""
    draw_disks(ax, object_disks, OBJECT_COLOUR)
    if polygon is not None:
        draw_polygon_outline(ax, polygon)
    if tool_disks is not None and len(tool_disks):
        draw_disks(ax, tool_disks, TOOL_COLOUR, alpha=0.9)
    ax.set_xlim(-half, half)
    ax.set_ylim(-half, half)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    if title:
        ax.set_title(title, fontsize=6, pad=2)
