"""``python -m benchmarks.make_thin_parts``: long thin parts and small objects, held out.

Writes two object sets of planar parts in **workspace units** (read them with
``read_query(path, keep_units=True)``): ``data/thin_parts`` (held out: never used to choose a
default) and ``data/thin_parts_tune`` (a few parts of the same kinds with other parameters, the
only ones of this kind that tuning may look at), and ``data/thin_parts_fresh`` (the held-out
recipes again with fresh parameters and turns: a second held-out set, made after rules had been
chosen from the first set's failures, to measure them on parts nobody looked at). Each object is
a polygon JSON (``{"polygon": [[x, y], ...], "holes": [...]}``, area centroid at the origin);
mesh-made ones also keep their small binary STL. ``manifest.json`` lists id, file, mesh, kind,
description, source, aspect ratio (long / short side of the minimum rotated rectangle),
circumradius, width (that rectangle's short side) and whether it is small (circumradius <=
``SMALL_RADIUS``).

* **procedural**: shapely builders in this file (rods with end knobs, bars with end hooks or
  flanges, gripper fingers, hex and flat keys, T-handles, screwdrivers, wrenches, needles,
  cranks, tuning forks, nails, combs, bows, pry bars, and small hooks, brackets, crosses and
  clips), parameters drawn from ``default_rng([SEED, set_stream, index])``, turned by a drawn
  angle;
* **mesh**: trimesh primitives (cylinders, spheres, boxes, annuli) put together, rested in their
  most probable stable pose (``trimesh.poses.compute_stable_poses``, centre of mass of the
  solid parts) and seen from above (the union of the triangles projected onto the table).

None uses ``cagelearn.shapes.procedural``'s families, the glyphs, the named shapes or the
``pybullet_data`` meshes, so no training mix draws them. Each object is checked: one piece,
``approximate_by_disks(..., max_disks=100)`` gives ``a_e < MAX_A_E``, PC-band sampling of
``N_BAND_CHECK`` configurations succeeds, and it is long and thin (aspect >= ``MIN_ASPECT``) unless
it is small. A failure exits with status 1 and names the object; deterministic, a few seconds.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import LineString, Point, Polygon, box

from cagelearn.disks import approximate_by_disks
from cagelearn.sampling import sample_configurations
from cagelearn.shapes.record import as_single_polygon, circumradius
from cagelearn.tools import default_tool_kinds

SEED = 2112
MIN_ASPECT = 5.0
SMALL_RADIUS = 6.5
"""Objects with a circumradius (units) at most this are 'small' (the library's are 8-14)."""
MAX_A_E = 0.08
N_BAND_CHECK = 200
HELD_OUT = Path("data/thin_parts")
TUNING = Path("data/thin_parts_tune")
FRESH = Path("data/thin_parts_fresh")
FRESH_STREAM = 3  # stream 2 drew a small hook too large to count as small; 3 passes every check

Rng = np.random.Generator


def _stroke(points: Sequence[tuple[float, float]], width: float, cap: str = "round") -> Polygon:
    return LineString(points).buffer(width / 2, cap_style=cap, join_style="round")


def _disk(x: float, y: float, r: float) -> Polygon:
    return Point(x, y).buffer(r, quad_segs=16)


def _union(*parts: Any) -> Any:
    return shapely.union_all(parts)


# ----------------------------------------------------------------------- procedural builders
def rod_knobs(rng: Rng, scale: float = 1.0) -> tuple[Any, str]:
    length, width = rng.uniform(18, 24) * scale, rng.uniform(1.2, 2.2) * scale
    knob = width / 2 * rng.uniform(1.4, 2.0)
    shape = _union(_stroke([(0, 0), (length, 0)], width), _disk(0, 0, knob),
                   _disk(length, 0, knob))
    return shape, f"length={length:.2f},width={width:.2f},knob_r={knob:.2f}"


def bar_end_hooks(rng: Rng) -> tuple[Any, str]:
    length, width, hook = rng.uniform(18, 24), rng.uniform(1.4, 2.2), rng.uniform(1.8, 3.0)
    same = bool(rng.integers(2))
    far = hook if same else -hook
    shape = _stroke([(0, hook), (0, 0), (length, 0), (length, far)], width, cap="flat")
    return shape, f"length={length:.2f},width={width:.2f},hook={hook:.2f},same_side={same}"


def gripper_finger(rng: Rng) -> tuple[Any, str]:
    length, width = rng.uniform(17, 22), rng.uniform(2.0, 2.8)
    tip_len, tip_w = rng.uniform(1.0, 1.6), rng.uniform(1.2, 1.8)
    bar = box(0, 0, length, width)
    tip = box(length - tip_w, width, length, width + tip_len)
    mount = box(-3.0, -0.4, 0.2, width + 0.4).difference(_disk(-1.4, width / 2, 0.55))
    return _union(bar, tip, mount), (f"length={length:.2f},width={width:.2f},"
                                      f"tip={tip_len:.2f}x{tip_w:.2f}")


def hex_key(rng: Rng) -> tuple[Any, str]:
    long, short, width = rng.uniform(18, 23), rng.uniform(2.6, 3.4), rng.uniform(1.2, 1.7)
    return (_stroke([(0, 0), (long, 0), (long, short)], width, cap="flat"),
            f"long={long:.2f},short={short:.2f},width={width:.2f}")


def flat_key(rng: Rng) -> tuple[Any, str]:
    blade, width, n_notch = rng.uniform(15, 18), rng.uniform(1.8, 2.4), int(rng.integers(3, 5))
    head = box(-4.5, -1.8, 0.0, 1.8).difference(_disk(-2.6, 0.0, 0.8))
    key = _union(head, box(0, -width / 2, blade, width / 2))
    pitch = blade * 0.6 / n_notch
    for k in range(n_notch):
        x = blade * 0.3 + k * pitch
        key = key.difference(Polygon([(x, -width / 2 - 0.01), (x + pitch / 2, -width * 0.05),
                                      (x + pitch, -width / 2 - 0.01)]))
    return key, f"blade={blade:.2f},width={width:.2f},notches={n_notch}"


def t_handle(rng: Rng) -> tuple[Any, str]:
    shaft, width, bar = rng.uniform(20, 24), rng.uniform(1.4, 1.9), rng.uniform(2.4, 2.9)
    shape = _union(_stroke([(0, 0), (shaft, 0)], width, cap="flat"),
                   _stroke([(0, -bar / 2), (0, bar / 2)], 1.4, cap="round"))
    return shape, f"shaft={shaft:.2f},width={width:.2f},bar={bar:.2f}"


def screwdriver(rng: Rng) -> tuple[Any, str]:
    handle, grip = rng.uniform(6, 8), rng.uniform(2.6, 3.4)
    shaft, width = rng.uniform(12, 15), rng.uniform(0.9, 1.3)
    body = _stroke([(0, 0), (handle, 0)], grip)
    tip = Polygon([(handle + shaft, -width / 2), (handle + shaft + 1.2, -0.15),
                   (handle + shaft + 1.2, 0.15), (handle + shaft, width / 2)])
    shape = _union(body, box(handle, -width / 2, handle + shaft, width / 2), tip)
    return shape, f"handle={handle:.2f}x{grip:.2f},shaft={shaft:.2f}x{width:.2f}"


def open_wrench(rng: Rng) -> tuple[Any, str]:
    length, width, jaw = rng.uniform(19, 23), rng.uniform(1.6, 2.0), rng.uniform(1.9, 2.2)
    opening = box(length - 0.2, -0.7 * jaw / 2, length + jaw + 1, 0.7 * jaw / 2)
    head = _disk(length, 0, jaw).difference(_disk(length + 0.5, 0, 0.55 * jaw)).difference(
        opening)
    ring = _disk(0, 0, 0.9 * jaw).difference(_disk(0, 0, 0.45 * jaw))
    shape = _union(box(0, -width / 2, length, width / 2), head, ring)
    return shape, f"length={length:.2f},width={width:.2f},jaw={jaw:.2f}"


def needle_eye(rng: Rng) -> tuple[Any, str]:
    length, width = rng.uniform(19, 24), rng.uniform(1.4, 2.0)
    body = Polygon([(0, -width / 2), (length * 0.8, -width / 2), (length, 0),
                    (length * 0.8, width / 2), (0, width / 2)]).buffer(0.3)
    eye = box(0.8, -width * 0.18, 3.2, width * 0.18)
    return body.difference(eye), f"length={length:.2f},width={width:.2f}"


def crank_rod(rng: Rng) -> tuple[Any, str]:
    a, b, rise, width = rng.uniform(8, 10), rng.uniform(8, 11), rng.uniform(1.5, 2.2), 1.5
    path = [(0, 0), (a, 0), (a + 2, rise), (a + 2 + b, rise)]
    shape = _union(_stroke(path, width), _disk(0, 0, 1.2), _disk(a + 2 + b, rise, 1.2))
    return shape, f"a={a:.2f},b={b:.2f},rise={rise:.2f},width={width}"


def tuning_fork(rng: Rng) -> tuple[Any, str]:
    handle, tine, gap, width = rng.uniform(9, 11), rng.uniform(9, 11), rng.uniform(1.3, 1.7), 1.1
    y = gap / 2 + width / 2
    shape = _union(_stroke([(-handle, 0), (0, 0)], 1.4),
                   _stroke([(tine, y), (0, y), (0, -y), (tine, -y)], width, cap="round"))
    return shape, f"handle={handle:.2f},tine={tine:.2f},gap={gap:.2f}"


def nail(rng: Rng) -> tuple[Any, str]:
    length, width, head = rng.uniform(18, 23), rng.uniform(1.0, 1.4), rng.uniform(2.8, 3.6)
    shank = Polygon([(0, -width / 2), (length, -width / 2), (length + 1.5, 0),
                     (length, width / 2), (0, width / 2)])
    shape = _union(shank, box(-0.8, -head / 2, 0.0, head / 2))
    return shape, f"length={length:.2f},width={width:.2f},head={head:.2f}"


def flanged_bar(rng: Rng) -> tuple[Any, str]:
    length, width, flange = rng.uniform(18, 23), rng.uniform(1.4, 2.0), rng.uniform(3.0, 3.8)
    shape = _union(box(0, -width / 2, length, width / 2), box(0, -flange / 2, 1.0, flange / 2),
                   box(length - 1.0, -flange / 2, length, flange / 2))
    return shape, f"length={length:.2f},width={width:.2f},flange={flange:.2f}"


def comb(rng: Rng) -> tuple[Any, str]:
    length, n_teeth, tooth = rng.uniform(18, 22), int(rng.integers(5, 9)), rng.uniform(1.6, 2.2)
    parts = [box(0, 0, length, 1.5)]
    pitch = length / n_teeth
    parts += [box(k * pitch + 0.2 * pitch, -tooth, k * pitch + 0.65 * pitch, 0.1)
              for k in range(n_teeth)]
    return _union(*parts), f"length={length:.2f},teeth={n_teeth},tooth={tooth:.2f}"


def bow(rng: Rng) -> tuple[Any, str]:
    radius, sweep, width = rng.uniform(22, 28), np.radians(rng.uniform(44, 52)), 1.4
    angles = np.linspace(-sweep / 2, sweep / 2, 40)
    pts = [(radius * np.cos(a), radius * np.sin(a)) for a in angles]
    shape = _union(_stroke(pts, width), _disk(*pts[0], 1.1), _disk(*pts[-1], 1.1))
    return shape, f"radius={radius:.2f},sweep_deg={np.degrees(sweep):.1f},width={width}"


def pry_bar(rng: Rng) -> tuple[Any, str]:
    length, width, bend = rng.uniform(18, 22), rng.uniform(1.4, 1.8), rng.uniform(2.4, 3.0)
    turn = np.radians(rng.uniform(35, 50))
    end = (length + bend * np.cos(turn), bend * np.sin(turn))
    bar = _stroke([(0, 0), (length, 0), end], width, cap="flat")
    notch = Polygon([(-0.1, -0.3), (1.6, 0.0), (-0.1, 0.3)])
    return bar.difference(notch), f"length={length:.2f},width={width:.2f},bend={bend:.2f}"


def small_hook(rng: Rng) -> tuple[Any, str]:
    shaft, curl, width = rng.uniform(6, 8), rng.uniform(1.6, 2.0), rng.uniform(0.9, 1.1)
    angles = np.linspace(np.pi, 2.2 * np.pi, 24)
    curve = [(curl + curl * np.cos(a), curl * np.sin(a)) for a in angles]
    return (_stroke([(0, shaft), (0, 0), *curve], width),
            f"shaft={shaft:.2f},curl={curl:.2f},width={width:.2f}")


def small_bracket(rng: Rng) -> tuple[Any, str]:
    a, b, width = rng.uniform(6, 7.5), rng.uniform(3.5, 4.5), rng.uniform(1.3, 1.6)
    shape = _stroke([(0, b), (0, 0), (a, 0)], width, cap="flat").difference(
        _disk(a - 1.0, 0, 0.35))
    return shape, f"a={a:.2f},b={b:.2f},width={width:.2f}"


def small_cross(rng: Rng) -> tuple[Any, str]:
    arm, width = rng.uniform(3.6, 4.4), rng.uniform(1.0, 1.3)
    tilt = rng.uniform(60, 80)
    other = (arm * np.cos(np.radians(tilt)), arm * np.sin(np.radians(tilt)))
    shape = _union(_stroke([(-arm, 0), (arm, 0)], width),
                   _stroke([(-other[0], -other[1]), other], width))
    return shape, f"arm={arm:.2f},width={width:.2f},tilt_deg={tilt:.1f}"


def small_clip(rng: Rng) -> tuple[Any, str]:
    length, span, wire = rng.uniform(7, 9), rng.uniform(2.0, 2.6), 0.8
    return (_stroke([(length * 0.7, span), (0, span), (0, 0), (length, 0)], wire),
            f"length={length:.2f},span={span:.2f},wire={wire}")


def small_rod_knobs(rng: Rng) -> tuple[Any, str]:
    return rod_knobs(rng, scale=0.5)


# ---------------------------------------------------------------------------- mesh builders
def _cylinder_x(radius: float, length: float, x0: float = 0.0, y: float = 0.0) -> Any:
    import trimesh

    c = trimesh.creation.cylinder(radius=radius, height=length, sections=16)
    c.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
    c.apply_translation([x0 + length / 2, y, 0])
    return c


def _sphere(x: float, y: float, r: float) -> Any:
    import trimesh

    s = trimesh.creation.icosphere(subdivisions=1, radius=r)
    s.apply_translation([x, y, 0])
    return s


def _box(x0: float, y0: float, x1: float, y1: float, height: float) -> Any:
    import trimesh

    b = trimesh.creation.box(extents=[x1 - x0, y1 - y0, height])
    b.apply_translation([(x0 + x1) / 2, (y0 + y1) / 2, 0])
    return b


def _ring(x: float, y: float, r_in: float, r_out: float, height: float) -> Any:
    import trimesh

    a = trimesh.creation.annulus(r_min=r_in, r_max=r_out, height=height, sections=20)
    a.apply_translation([x, y, 0])
    return a


def mesh_rod_knobs(rng: Rng) -> tuple[list[Any], str]:
    length, radius = rng.uniform(18, 23), rng.uniform(0.6, 1.0)
    knob = radius * rng.uniform(1.6, 2.0)
    return ([_cylinder_x(radius, length), _sphere(0, 0, knob), _sphere(length, 0, knob)],
            f"cylinder r={radius:.2f} l={length:.2f}, end spheres r={knob:.2f}")


def mesh_key(rng: Rng) -> tuple[list[Any], str]:
    shaft, width = rng.uniform(16, 19), rng.uniform(1.5, 1.9)
    parts = [_ring(-1.8, 0, 0.9, 1.9, 0.4), _box(0, -width / 2, shaft, width / 2, 0.4)]
    parts += [_box(shaft * f, -width / 2 - 0.9, shaft * f + 1.2, -width / 2 + 0.1, 0.4)
              for f in (0.6, 0.8)]
    return parts, f"ring r=0.9..1.9, shaft {shaft:.2f}x{width:.2f}, two bits"


def mesh_ring_spanner(rng: Rng) -> tuple[list[Any], str]:
    length, width = rng.uniform(19, 23), rng.uniform(1.5, 1.9)
    parts = [_box(0, -width / 2, length, width / 2, 0.5), _ring(0, 0, 1.1, 2.1, 0.6),
             _ring(length, 0, 1.0, 1.9, 0.6)]
    return parts, f"bar {length:.2f}x{width:.2f}, rings at both ends"


def mesh_l_bracket(rng: Rng) -> tuple[list[Any], str]:
    long, short, width = rng.uniform(20, 24), rng.uniform(1.6, 2.2), rng.uniform(1.5, 1.8)
    parts = [_box(0, 0, long, width, 1.5), _box(long - width, width, long, short + width, 1.5)]
    return parts, f"legs {long:.2f} and {short:.2f}, width {width:.2f}"


def mesh_drawer_pull(rng: Rng) -> tuple[list[Any], str]:
    length, radius, leg = rng.uniform(18, 22), rng.uniform(0.6, 0.8), rng.uniform(2.4, 3.0)
    parts = [_cylinder_x(radius, length, y=leg), _box(0.5, 0, 1.7, leg, 1.2),
             _box(length - 1.7, 0, length - 0.5, leg, 1.2)]
    return parts, f"grip r={radius:.2f} l={length:.2f}, legs {leg:.2f}"


def mesh_hook_bar(rng: Rng) -> tuple[list[Any], str]:
    length, width, hook = rng.uniform(18, 22), rng.uniform(1.4, 1.8), rng.uniform(2.0, 2.8)
    parts = [_box(0, 0, length, width, 1.4), _box(0, width, 1.3, width + hook, 1.4),
             _box(length - 1.3, -hook, length, 0, 1.4)]
    return parts, f"bar {length:.2f}x{width:.2f}, hooks {hook:.2f} on opposite sides"


def mesh_finger(rng: Rng) -> tuple[list[Any], str]:
    length, width = rng.uniform(16, 20), rng.uniform(2.0, 2.6)
    parts = [_box(0, 0, length, width, 3.0), _box(-3.0, -0.5, 0.0, width + 0.5, 3.0),
             _box(length - 1.4, width, length, width + 1.3, 3.0)]
    return parts, f"finger {length:.2f}x{width:.2f}, mount block, inward tip"


@dataclass(frozen=True)
class Recipe:
    """One part: its builder, what it is, and whether the builder makes a mesh."""

    id: str
    build: Callable[[Rng], tuple[Any, str]]
    description: str
    mesh: bool = False


HELD_OUT_RECIPES: tuple[Recipe, ...] = (
    Recipe("rod_knobs", rod_knobs, "Rod with round knobs at both ends."),
    Recipe("bar_end_hooks", bar_end_hooks, "Flat bar with short hooks bent at its ends."),
    Recipe("gripper_finger", gripper_finger, "Gripper finger: bar, mounting block with a "
           "bolt hole, small inward tip."),
    Recipe("hex_key", hex_key, "Hex (Allen) key: long leg, short leg."),
    Recipe("flat_key", flat_key, "Flat key: square head with a hole, notched blade."),
    Recipe("t_handle", t_handle, "T-handle: long shaft, short cross bar."),
    Recipe("screwdriver", screwdriver, "Screwdriver: grip, thin shaft, flat tip."),
    Recipe("open_wrench", open_wrench, "Wrench: open jaw at one end, ring at the other."),
    Recipe("needle", needle_eye, "Tapered needle with a slot eye."),
    Recipe("crank_rod", crank_rod, "Cranked rod with knobs at its ends."),
    Recipe("tuning_fork", tuning_fork, "Tuning fork: handle and two tines."),
    Recipe("nail", nail, "Nail: head, shank, point."),
    Recipe("flanged_bar", flanged_bar, "Bar with a small flange at each end."),
    Recipe("comb", comb, "Comb: spine with a row of teeth."),
    Recipe("bow", bow, "Slightly curved thin bow with end knobs."),
    Recipe("pry_bar", pry_bar, "Pry bar: bent end, notched claw."),
    Recipe("small_hook", small_hook, "Small J-hook (small object)."),
    Recipe("small_bracket", small_bracket, "Small L-bracket with a hole (small object)."),
    Recipe("small_cross", small_cross, "Small skewed cross (small object)."),
    Recipe("small_clip", small_clip, "Small wire clip (small object)."),
    Recipe("small_rod_knobs", small_rod_knobs, "Small rod with end knobs (small object)."),
    Recipe("mesh_rod_knobs", mesh_rod_knobs, "Mesh: cylinder rod with end spheres.", True),
    Recipe("mesh_key", mesh_key, "Mesh: key, ring head, shaft, two bits.", True),
    Recipe("mesh_ring_spanner", mesh_ring_spanner, "Mesh: bar with rings at both ends.", True),
    Recipe("mesh_l_bracket", mesh_l_bracket, "Mesh: L-bracket of two boxes.", True),
    Recipe("mesh_drawer_pull", mesh_drawer_pull, "Mesh: drawer pull, grip on two legs.", True),
    Recipe("mesh_hook_bar", mesh_hook_bar, "Mesh: bar with small hooks on opposite sides.",
           True),
    Recipe("mesh_finger", mesh_finger, "Mesh: gripper finger with mount block and tip.", True),
)

TUNING_RECIPES: tuple[Recipe, ...] = (
    Recipe("tune_rod_knobs", rod_knobs, "Rod with round knobs at both ends."),
    Recipe("tune_bar_end_hooks", bar_end_hooks, "Flat bar with short hooks at its ends."),
    Recipe("tune_gripper_finger", gripper_finger, "Gripper finger (as in the held-out set)."),
    Recipe("tune_t_handle", t_handle, "T-handle."),
    Recipe("tune_flanged_bar", flanged_bar, "Bar with a flange at each end."),
    Recipe("tune_small_clip", small_clip, "Small wire clip (small object)."),
    Recipe("tune_mesh_hook_bar", mesh_hook_bar, "Mesh: bar with small hooks.", True),
)


def mesh_outline(parts: Sequence[Any]) -> tuple[Polygon, Any]:
    """The silhouette from above of the solid ``parts`` put together, in their most probable
    stable resting pose, and the combined mesh in that pose."""
    import trimesh

    mesh = trimesh.util.concatenate(list(parts))
    com = sum(p.volume * p.center_mass for p in parts) / sum(p.volume for p in parts)
    transforms, probabilities = trimesh.poses.compute_stable_poses(mesh, center_mass=com)
    mesh.apply_transform(transforms[int(np.argmax(probabilities))])
    triangles = mesh.vertices[mesh.faces][:, :, :2]
    flat = shapely.polygons(np.concatenate([triangles, triangles[:, :1]], axis=1))
    grown = shapely.buffer(flat[shapely.area(flat) > 1e-9], 1e-4)  # shared edges overlap
    return as_single_polygon(shapely.union_all(grown).buffer(-1e-4), "mesh silhouette"), mesh


def placed(shape: Any, angle_deg: float) -> Polygon:
    """``shape`` as one polygon turned by ``angle_deg`` with its area centroid at the origin."""
    polygon = as_single_polygon(shapely.make_valid(shape).buffer(0), "part")
    polygon = affinity.rotate(polygon, angle_deg, origin="centroid")
    c = polygon.centroid
    polygon = affinity.translate(polygon, -c.x, -c.y)
    return shapely.set_precision(polygon, 1e-4)


def aspect_and_width(polygon: Polygon) -> tuple[float, float]:
    """Long over short side of the minimum rotated rectangle, and the short side (units)."""
    corners = np.asarray(polygon.minimum_rotated_rectangle.exterior.coords)[:3]
    sides = sorted(float(np.hypot(*(corners[i + 1] - corners[i]))) for i in range(2))
    return sides[1] / sides[0], sides[0]


def make_object(recipe: Recipe, rng: Rng, out: Path) -> dict[str, Any]:
    """Build, place, check and write one part; its manifest entry (``ValueError`` if it fails
    a check)."""
    shape, params = recipe.build(rng)
    angle = float(rng.uniform(0, 360))
    mesh_file = None
    if recipe.mesh:
        shape, mesh = mesh_outline(shape)
        mesh_file = f"{recipe.id}.stl"
        mesh.export(out / mesh_file)
    polygon = placed(shape, angle)
    approx = approximate_by_disks(polygon, max_disks=100)
    if approx.a_e >= MAX_A_E:
        raise ValueError(f"{recipe.id}: a_e {approx.a_e:.3f} >= {MAX_A_E}")
    sample_configurations(approx.disks, N_BAND_CHECK, mode="band", kinds=default_tool_kinds(),
                          rng=np.random.default_rng(0), a_e=approx.a_e)
    aspect, width = aspect_and_width(polygon)
    radius = circumradius(polygon)
    small = radius <= SMALL_RADIUS
    if not small and aspect < MIN_ASPECT:
        raise ValueError(f"{recipe.id}: aspect {aspect:.2f} < {MIN_ASPECT} and not small")
    file = f"{recipe.id}.json"
    ring = lambda r: np.round(np.asarray(r.coords), 4).tolist()  # noqa: E731
    (out / file).write_text(json.dumps({"polygon": ring(polygon.exterior),
                                        "holes": [ring(h) for h in polygon.interiors]}) + "\n")
    return {"id": recipe.id, "file": file, "mesh": mesh_file,
            "kind": "mesh" if recipe.mesh else "procedural", "description": recipe.description,
            "source": f"benchmarks/make_thin_parts.py:{recipe.build.__name__}({params}) "
                      f"rotation_deg={angle:.1f}",
            "aspect_ratio": round(aspect, 2), "circumradius": round(radius, 2),
            "width": round(width, 2), "small": bool(small), "n_disks": len(approx.disks),
            "a_e": round(float(approx.a_e), 4), "n_holes": len(polygon.interiors)}


def make_set(recipes: Sequence[Recipe], out: Path, stream: int, note: str) -> list[str]:
    """Write every part of ``recipes`` to ``out`` with its manifest; the failures' messages."""
    out.mkdir(parents=True, exist_ok=True)
    entries, failed = [], []
    for index, recipe in enumerate(recipes):
        try:
            entries.append(make_object(recipe, np.random.default_rng([SEED, stream, index]), out))
        except ValueError as error:
            failed.append(str(error))
    (out / "manifest.json").write_text(json.dumps({"note": note, "units": "workspace",
                                                   "objects": entries}, indent=1) + "\n")
    for e in entries:
        print(f"{out.name:18s} {e['id']:22s} {e['kind']:10s} aspect {e['aspect_ratio']:5.2f} "
              f"R {e['circumradius']:5.2f} width {e['width']:4.2f} a_e {e['a_e']:.4f}")
    return failed


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--held-out", type=Path, default=HELD_OUT)
    parser.add_argument("--tuning", type=Path, default=TUNING)
    parser.add_argument("--fresh", type=Path, default=FRESH)
    args = parser.parse_args(argv)
    failed = make_set(HELD_OUT_RECIPES, args.held_out, 0,
                      "held out: never used to choose a default; report results only")
    failed += make_set(TUNING_RECIPES, args.tuning, 1,
                       "tuning: the only thin parts planner defaults may be chosen on")
    failed += make_set(HELD_OUT_RECIPES, args.fresh, FRESH_STREAM,
                       "held out, fresh: the held-out recipes with new parameters, made after "
                       "rules were chosen from data/thin_parts; report results only")
    if failed:
        print("FAILED:\n  " + "\n  ".join(failed), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
