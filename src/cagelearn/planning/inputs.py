"""A user's object from a file: a photo or mask, a mesh, a polygon or a union of disks.

* ``.png``, ``.jpg``, ``.jpeg``, ``.bmp``, ``.tif``, ``.tiff``: a photo or mask
  (:func:`cagelearn.acquisition.photo.read_photo`: Otsu threshold, one piece).
* ``.stl``, ``.obj``, ``.ply``: a 3-D mesh, made planar as the datasets' mesh objects are
  (:func:`cagelearn.shapes.meshes.mesh_file_outline`): its most probable stable resting pose on
  a table, seen from above (the silhouette, one piece). Needs ``cagelearn[meshes]``.
* ``.npy``: shape ``(N, 2)`` polygon vertices or ``(N, 3)`` disks ``x, y, r``.
* ``.json``: an object with a ``"polygon"`` key (``[[x, y], ...]``, optional ``"holes"``: a list
  of such rings) or a ``"disks"`` key (``[[x, y, r], ...]``).

Like photos, meshes, polygons and disks are normalised to the workspace: area centroid at the
origin, circumradius ``DEFAULT_CIRCUMRADIUS`` units. With ``keep_units=True`` meshes, polygons and
disks are taken as workspace units as they are. ``workspace = (input - input_origin) * scale``
(for a mesh, ``input`` is its ``x, y`` in the resting pose).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from shapely.errors import GEOSException
from shapely.geometry import Point

from cagelearn.acquisition.photo import PhotoQuery, read_photo
from cagelearn.disks import approximate_by_disks
from cagelearn.geometry import Disks, as_disks
from cagelearn.shapes import DEFAULT_CIRCUMRADIUS
from cagelearn.shapes.meshes import RestingPose, mesh_file_outline
from cagelearn.shapes.record import as_single_polygon, normalize_polygon, polygon_frame

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")
MESH_SUFFIXES = (".stl", ".obj", ".ply")


@dataclass(frozen=True)
class ObjectQuery:
    """An object read from a file, in workspace units.

    Attributes:
        path: the file it came from.
        kind: ``"image"``, ``"mesh"``, ``"polygon"`` or ``"disks"``.
        disks: the object's disks ``(N, 3)`` (the disk approximation of a photo, mesh or
            polygon).
        a_e: the approximation error of those disks (0 for disks given as such).
        scale: workspace units per input unit (per pixel for an image).
        input_origin: the input point ``(x, y)`` that became the origin (for an image the pixel
            ``(col, row)``).
        photo: the photo with its pixel frame (images only).
        resting_pose: the pose the mesh rests in, its ``transform`` (4, 4) taking the file's
            coordinates to the table frame (z up) whose ``x, y`` are the input (meshes only).
    """

    path: str
    kind: str
    disks: Disks
    a_e: float
    scale: float
    input_origin: tuple[float, float]
    photo: PhotoQuery | None = None
    resting_pose: RestingPose | None = None

    def frame(self) -> dict[str, Any]:
        """How the input maps to the workspace, for ``proposals.json``."""
        rule = ("pixel (col, row) = input_origin + (x, -y) / scale" if self.kind == "image"
                else "(x, y) = (input - input_origin) * scale")
        frame = {"kind": self.kind, "scale": self.scale, "input_origin": list(self.input_origin),
                 "rule": rule}
        if self.resting_pose is not None:
            frame["rule"] += "; input = the mesh's (x, y) after resting_pose.transform"
            frame["resting_pose"] = {"index": self.resting_pose.index,
                                     "probability": self.resting_pose.probability,
                                     "transform": self.resting_pose.transform.tolist()}
        return frame


def read_query(path: str | os.PathLike, *, keep_units: bool = False, max_disks: int = 100
               ) -> ObjectQuery:
    """The object in the file at ``path`` (module docstring); ``ValueError`` naming the file for
    a missing or unreadable file, a wrong shape or key, or an object that is not one piece."""
    file = Path(path)
    if not file.is_file():
        raise ValueError(f"query file {os.fspath(path)!r} does not exist")
    suffix = file.suffix.lower()
    if suffix in IMAGE_SUFFIXES:
        photo = read_photo(file, max_disks=max_disks)
        return ObjectQuery(os.fspath(path), "image", photo.disks, photo.a_e,
                           1.0 / photo.pixels_per_unit, photo.origin, photo)
    if suffix in MESH_SUFFIXES:
        try:
            outline, pose = mesh_file_outline(file)
        except ImportError as error:  # the meshes extra is not installed
            raise ValueError(f"query file {os.fspath(path)!r}: {error}") from None
        return _placed(file, "mesh", outline, keep_units, max_disks, pose)
    if suffix == ".npy":
        try:
            array = np.load(file, allow_pickle=False)
        except (OSError, ValueError) as error:
            raise ValueError(f"cannot read {os.fspath(path)!r} as a .npy array: {error}") from None
        if array.ndim == 2 and array.shape[1] == 2:
            return _from_polygon(file, array, [], keep_units, max_disks)
        if array.ndim == 2 and array.shape[1] == 3:
            return _from_disks(file, array, keep_units)
        raise ValueError(f"{os.fspath(path)!r} holds an array of shape {array.shape}; expected "
                         "(N, 2) polygon vertices or (N, 3) disks x, y, r")
    if suffix == ".json":
        return _from_json(file, keep_units, max_disks)
    raise ValueError(f"query file {os.fspath(path)!r}: unknown type {suffix!r}; expected an "
                     f"image ({', '.join(IMAGE_SUFFIXES)}), a mesh ({', '.join(MESH_SUFFIXES)}),"
                     " .npy or .json")


def _from_json(file: Path, keep_units: bool, max_disks: int) -> ObjectQuery:
    try:
        content = json.loads(file.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ValueError(f"cannot read {str(file)!r} as JSON: {error}") from None
    keys = [k for k in ("polygon", "disks") if isinstance(content, dict) and k in content]
    if len(keys) != 1:
        raise ValueError(f"{str(file)!r} must hold a JSON object with exactly one of the keys "
                         "'polygon' or 'disks'")
    try:
        if keys[0] == "disks":
            return _from_disks(file, np.asarray(content["disks"], dtype=np.float64), keep_units)
        holes = [np.asarray(h, dtype=np.float64) for h in content.get("holes", [])]
        exterior = np.asarray(content["polygon"], dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{str(file)!r}: {keys[0]!r} is not a list of numbers: {error}") from None
    if exterior.ndim != 2 or exterior.shape[1] != 2:
        raise ValueError(f"{str(file)!r}: 'polygon' must be a list of [x, y] pairs, got shape "
                         f"{exterior.shape}")
    return _from_polygon(file, exterior, holes, keep_units, max_disks)


def _from_polygon(file: Path, exterior: np.ndarray, holes: list[np.ndarray], keep_units: bool,
                  max_disks: int) -> ObjectQuery:
    name = f"the polygon in {str(file)!r}"
    try:
        polygon = as_single_polygon(shapely.Polygon(exterior, holes), name)
    except (ValueError, GEOSException) as error:
        raise ValueError(f"{name} is not a valid polygon: {error}") from None
    return _placed(file, "polygon", polygon, keep_units, max_disks)


def _placed(file: Path, kind: str, polygon: shapely.Polygon, keep_units: bool, max_disks: int,
            resting_pose: RestingPose | None = None) -> ObjectQuery:
    """The query of one valid ``polygon`` (input units), normalised unless ``keep_units``."""
    scale, origin, placed = 1.0, (0.0, 0.0), polygon
    if not keep_units:
        centre, extent = polygon_frame(polygon)
        scale, origin = DEFAULT_CIRCUMRADIUS / extent, (float(centre[0]), float(centre[1]))
        placed = normalize_polygon(polygon, DEFAULT_CIRCUMRADIUS)
    approximation = approximate_by_disks(placed, max_disks=max_disks)
    return ObjectQuery(str(file), kind, approximation.disks, float(approximation.a_e),
                       float(scale), origin, resting_pose=resting_pose)


def _from_disks(file: Path, array: np.ndarray, keep_units: bool) -> ObjectQuery:
    disks = as_disks(array, f"the disks in {str(file)!r}")
    union = shapely.union_all([Point(x, y).buffer(r, quad_segs=32) for x, y, r in disks])
    outline = as_single_polygon(union, f"the disks in {str(file)!r}")  # one piece
    if keep_units:
        return ObjectQuery(str(file), "disks", disks, 0.0, 1.0, (0.0, 0.0))
    centre, _ = polygon_frame(outline)
    extent = float(np.max(np.hypot(disks[:, 0] - centre[0], disks[:, 1] - centre[1])
                          + disks[:, 2]))
    scale = DEFAULT_CIRCUMRADIUS / extent
    placed = np.column_stack([(disks[:, :2] - centre) * scale, disks[:, 2] * scale])
    return ObjectQuery(str(file), "disks", placed, 0.0, float(scale),
                       (float(centre[0]), float(centre[1])))
