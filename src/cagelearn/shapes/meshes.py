"""Planar objects from 3-D meshes of graspable objects, as the paper made its objects from
Dex-Net's meshes.

A mesh is put in one of its quasi-static **stable resting poses** on a table (the poses and
their probabilities come from ``trimesh.poses.compute_stable_poses``: the faces of the convex
hull the centre of mass projects into, each weighted by the fraction of random drops that settle
on it). The planar object is then either

- ``"projection"`` (the default): the silhouette seen from above, i.e. the union of all
  horizontal cross-sections. Caging tools that reach down to the table meet the whole vertical
  extent of the object, so this is the obstacle they really face; a single cross-section would
  let a tool pass under an overhang the real object blocks. It is also what a top-down camera
  sees, the view the pipeline's images are taken from.
- ``"section"``: the cross-section at ``height_fraction`` of the resting height (the paper's
  "slices"), for tools held at a fixed height above the table. It needs a closed (watertight)
  surface to give closed outlines.

Meshes are read as data from the ``pybullet_data`` folder that the ``pybullet`` package installs:
its 1,000 random grasping objects ``random_urdfs/NNN/NNN.obj`` form the training pool, and a few
real objects (duck, teddy, bunny, ...) are kept out of it as novel test objects. Any other mesh
file goes the same way (:func:`mesh_file_outline`, e.g. a user's query). Both packages
(``trimesh``, ``pybullet``) are the optional extra ``cagelearn[meshes]``.
"""

from __future__ import annotations

import os
from collections import Counter
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from shapely.geometry import Polygon

from cagelearn.shapes.record import (
    DEFAULT_CIRCUMRADIUS,
    ShapeRecord,
    as_single_polygon,
    normalize_polygon,
)

SLICE_MODES: tuple[str, ...] = ("projection", "section")
"""How a resting mesh becomes a planar object (see the module docstring)."""

MESH_POOL_SIZE: int = 1000
"""Meshes in the training pool: ``random_urdfs/000`` .. ``random_urdfs/999`` of pybullet_data."""

HELD_OUT_MESHES: dict[str, str] = {
    "duck": "duck.obj",
    "teddy": "teddy2_VHACD_CHs.obj",
    "bunny": "bunny.obj",
    "mug": "objects/mug.obj",
    "lego": "lego/lego.obj",
    "torus": "torus/torus_textured.obj",
}
"""Real objects of pybullet_data that no training mix draws (the pool is ``random_urdfs`` only):
name -> mesh file relative to the pybullet_data folder."""

_MAX_MESH_DRAWS = 50
_MIN_FACE_AREA = 1e-12  # relative area under which projected (edge-on) triangles are dropped
_MIN_PART_FRACTION = 1e-3
_FLAT = 1e-9  # a mesh is flat where its vertices' spread across their plane is below this share
_EXTRA = "pip install 'cagelearn[meshes]' (trimesh and pybullet)"


class MeshSkipped(ValueError):
    """A mesh (or its pose) gives no usable planar object; ``reason`` is a short count key."""

    def __init__(self, reason: str, detail: str) -> None:
        super().__init__(f"{detail} ({reason})")
        self.reason = reason


@dataclass(frozen=True)
class RestingPose:
    """One stable resting pose: ``transform`` (4, 4) puts the mesh on the plane z = 0 (z up);
    ``probability`` is the fraction of random drops that end in it."""

    index: int
    transform: np.ndarray
    probability: float


def mesh_data_path() -> Path:
    """The pybullet_data folder; ``ImportError`` saying how to install it if it is missing."""
    try:
        import pybullet_data
    except ImportError as exc:
        raise ImportError(f"mesh objects read pybullet_data's meshes: {_EXTRA}") from exc
    return Path(pybullet_data.getDataPath())


def pool_mesh_file(pool_index: int) -> str:
    """The training-pool mesh ``pool_index`` (0 .. MESH_POOL_SIZE - 1), relative to the
    pybullet_data folder."""
    if not 0 <= pool_index < MESH_POOL_SIZE:
        raise ValueError(f"pool_index must be in 0..{MESH_POOL_SIZE - 1}, got {pool_index}")
    return f"random_urdfs/{pool_index:03d}/{pool_index:03d}.obj"


def _trimesh() -> Any:
    """The ``trimesh`` module; ``ImportError`` saying how to install it if it is missing."""
    try:
        import trimesh
    except ImportError as exc:
        raise ImportError(f"mesh objects are loaded with trimesh: {_EXTRA}") from exc
    return trimesh


def read_mesh(path: str | os.PathLike, name: str) -> Any:
    """The ``trimesh.Trimesh`` in the file at ``path`` (any format trimesh reads: ``.stl``,
    ``.obj``, ``.ply``, ...), merged into one mesh. Raises :class:`MeshSkipped` naming it
    (``name``) for a file trimesh cannot parse (``"unreadable"``) or one without faces
    (``"empty"``)."""
    trimesh = _trimesh()
    try:
        mesh = trimesh.load(path, force="mesh", process=True)
    except Exception as exc:  # trimesh's parsers fail on a bad file with many error types
        raise MeshSkipped("unreadable", f"cannot read mesh {name!r}: "
                          f"{type(exc).__name__}: {exc}") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise MeshSkipped("empty", f"mesh {name!r} has no faces")
    return mesh


@cache
def load_mesh(mesh_file: str) -> Any:
    """The ``trimesh.Trimesh`` of ``mesh_file`` (relative to the pybullet_data folder), merged
    into one mesh. Raises ``FileNotFoundError`` naming a missing file."""
    path = mesh_data_path() / mesh_file
    if not path.is_file():
        raise FileNotFoundError(f"mesh file {mesh_file!r} is not in pybullet_data ({path})")
    return read_mesh(path, mesh_file)


def stable_poses(mesh: Any, name: str) -> tuple[RestingPose, ...]:
    """The stable resting poses of the ``trimesh.Trimesh`` ``mesh``, most probable first
    (deterministic). Raises :class:`MeshSkipped` naming it (``name``) for a flat mesh (all
    vertices in one plane: no volume to rest on) or one without a pose."""
    spread = np.linalg.svd(mesh.vertices - mesh.vertices.mean(axis=0), compute_uv=False)
    if spread[-1] <= _FLAT * spread[0]:
        raise MeshSkipped("flat", f"mesh {name!r} is flat (all its vertices lie in one plane), "
                          "so it has no resting pose; give its outline as a polygon instead")
    transforms, probabilities = _trimesh().poses.compute_stable_poses(mesh)
    if len(probabilities) == 0:
        raise MeshSkipped("no pose", f"mesh {name!r} has no stable resting pose")
    order = np.argsort(-np.asarray(probabilities), kind="stable")
    return tuple(
        RestingPose(index=int(k), transform=np.asarray(transforms[k]), probability=float(p))
        for k, p in zip(order, np.asarray(probabilities)[order], strict=True)
    )


@cache
def resting_poses(mesh_file: str) -> tuple[RestingPose, ...]:
    """The stable resting poses of ``mesh_file`` (pybullet_data), most probable first."""
    return stable_poses(load_mesh(mesh_file), mesh_file)


def mesh_outline(
    mesh_file: str, pose: RestingPose, mode: str = "projection", height_fraction: float = 0.5
) -> Polygon:
    """The planar object of ``mesh_file`` (pybullet_data) resting in ``pose`` (mesh units,
    unnormalised): :func:`resting_outline` of its mesh."""
    return resting_outline(load_mesh(mesh_file), mesh_file, pose, mode, height_fraction)


def mesh_file_outline(path: str | os.PathLike, mode: str = "projection"
                      ) -> tuple[Polygon, RestingPose]:
    """The planar object of the mesh in the file at ``path`` (any format trimesh reads) in its
    most probable stable resting pose, and that pose: the held-out meshes' rule. Mesh units,
    unnormalised; :class:`MeshSkipped` naming the file as :func:`read_mesh`,
    :func:`stable_poses` and :func:`resting_outline` raise it."""
    name = os.fspath(path)
    mesh = read_mesh(path, name)
    pose = stable_poses(mesh, name)[0]
    return resting_outline(mesh, name, pose, mode), pose


def resting_outline(
    mesh: Any, name: str, pose: RestingPose, mode: str = "projection",
    height_fraction: float = 0.5,
) -> Polygon:
    """The planar object of the ``trimesh.Trimesh`` ``mesh`` (called ``name`` in messages)
    resting in ``pose`` (mesh units, unnormalised).

    ``mode`` is one of :data:`SLICE_MODES`; ``height_fraction`` (in (0, 1)) places the
    ``"section"`` plane. Raises :class:`MeshSkipped` for an open mesh in section mode, an empty
    slice or one of several separate pieces.
    """
    if mode not in SLICE_MODES:
        raise ValueError(f"mode must be one of {SLICE_MODES}, got {mode!r}")
    mesh = mesh.copy()
    mesh.apply_transform(pose.transform)
    if mode == "projection":
        outline = _projection(mesh)
    else:
        if not 0 < height_fraction < 1:
            raise ValueError(f"height_fraction must be in (0, 1), got {height_fraction}")
        if not mesh.is_watertight:
            raise MeshSkipped("not watertight", f"mesh {name!r} is open; a section of it "
                              "has no closed outline")
        outline = _section(mesh, height_fraction)
    name = f"{mode} of mesh {name!r} in pose {pose.index}"
    if outline.is_empty or outline.area <= 0:
        raise MeshSkipped("empty slice", f"the {name} is empty")
    try:
        return as_single_polygon(_cleaned(outline), name)
    except ValueError as exc:
        raise MeshSkipped("several pieces", str(exc)) from exc


def _cleaned(outline: shapely.Geometry) -> shapely.Geometry:
    """``outline`` made valid, less the pieces and holes under ``_MIN_PART_FRACTION`` of its
    area: crumbs and slivers left by rounding, not parts or openings of the object."""
    outline = shapely.make_valid(outline)
    pieces = [g for g in getattr(outline, "geoms", [outline]) if isinstance(g, Polygon)]
    least = _MIN_PART_FRACTION * sum(p.area for p in pieces)
    cleaned = [
        Polygon(p.exterior, [r for r in p.interiors if Polygon(r).area >= least])
        for p in pieces
        if p.area >= least
    ]
    return shapely.make_valid(shapely.union_all(cleaned)) if cleaned else Polygon()


def _projection(mesh: Any) -> shapely.Geometry:
    """Union of the mesh's triangles projected onto z = 0."""
    triangles = mesh.vertices[mesh.faces][:, :, :2]
    a, b, c = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    ab, ac = b - a, c - a
    area = 0.5 * np.abs(ab[:, 0] * ac[:, 1] - ab[:, 1] * ac[:, 0])
    triangles = triangles[area > _MIN_FACE_AREA * max(float(np.max(area)), 1.0)]
    polygons = shapely.polygons(np.concatenate([triangles, triangles[:, :1]], axis=1))
    # grown by one grid step so that triangles sharing an edge overlap (robust union), then shrunk
    grown = shapely.buffer(polygons, _grid(mesh), join_style="mitre")
    union = shapely.union_all(grown).buffer(-_grid(mesh), join_style="mitre")
    return union.simplify(_grid(mesh), preserve_topology=True)


def _section(mesh: Any, height_fraction: float) -> shapely.Geometry:
    """Union over the mesh's bodies of their cross-sections at ``height_fraction`` of its height
    (each body on its own, so overlapping bodies do not cancel by the even-odd rule)."""
    low, high = mesh.bounds[:, 2]
    origin = [0.0, 0.0, low + height_fraction * (high - low)]
    pieces = []
    for body in mesh.split(only_watertight=False):
        path = body.section(plane_normal=[0, 0, 1], plane_origin=origin)
        if path is None:
            continue
        planar, _ = path.to_2D(to_2D=np.eye(4))
        pieces.extend(planar.polygons_full)
    if not pieces:
        return Polygon()
    return shapely.union_all(shapely.make_valid(pieces))


def _grid(mesh: Any) -> float:
    """Precision grid of the planar outline (mesh units): 1e-4 of the mesh's largest extent."""
    return 1e-4 * float(np.max(mesh.extents))


def draw_mesh_outline(
    rng: np.random.Generator,
    mode: str = "projection",
    height_fraction: float = 0.5,
    skipped: Counter[str] | None = None,
    first_mesh: int | None = None,
) -> tuple[Polygon, str]:
    """Training-pool mesh ``first_mesh`` (default: a random one) in a random resting pose drawn
    by its probability: ``(outline, source)``. A mesh that gives no usable object is replaced
    by a random one drawn from ``rng`` and counted in ``skipped`` by reason."""
    for attempt in range(_MAX_MESH_DRAWS):
        choice = first_mesh if attempt == 0 and first_mesh is not None else None
        mesh_file = pool_mesh_file(int(rng.integers(MESH_POOL_SIZE)) if choice is None else choice)
        try:
            poses = resting_poses(mesh_file)
            weights = np.array([p.probability for p in poses])
            pose = poses[int(rng.choice(len(poses), p=weights / weights.sum()))]
            outline = mesh_outline(mesh_file, pose, mode, height_fraction)
        except MeshSkipped as skip:
            if skipped is not None:
                skipped[skip.reason] += 1
            last = skip
            continue
        return outline, mesh_source(mesh_file, pose, mode, height_fraction)
    raise RuntimeError(f"no usable mesh in {_MAX_MESH_DRAWS} draws; last: {last}")


def mesh_source(mesh_file: str, pose: RestingPose, mode: str, height_fraction: float) -> str:
    """The ``source`` text of a mesh object: ``mesh:<file>:pose <k> (p=...):<slice>``."""
    where = "projection" if mode == "projection" else f"section at {height_fraction:g} height"
    return f"mesh:{mesh_file}:pose {pose.index} (p={pose.probability:.3f}):{where}"


def held_out_mesh_shape(
    name: str, circumradius: float = DEFAULT_CIRCUMRADIUS, mode: str = "projection"
) -> ShapeRecord:
    """The held-out real mesh ``name`` (a key of :data:`HELD_OUT_MESHES`) in its most probable
    resting pose, normalised to ``circumradius`` workspace units; family ``"mesh"``."""
    if name not in HELD_OUT_MESHES:
        raise ValueError(f"unknown held-out mesh {name!r}; known: {sorted(HELD_OUT_MESHES)}")
    mesh_file = HELD_OUT_MESHES[name]
    pose = resting_poses(mesh_file)[0]
    outline = mesh_outline(mesh_file, pose, mode)
    return ShapeRecord(
        id=f"mesh-{name}",
        family="mesh",
        source=mesh_source(mesh_file, pose, mode, 0.5),
        polygon=normalize_polygon(outline, circumradius),
    )
