"""Procedural shape families: each a sampler of parameters and a pure geometry builder.

A family's ``sample(rng)`` draws a parameter dict from a ``numpy.random.Generator``;
``build(**params)`` turns it into a shapely geometry in unitless coordinates (about unit size),
which the library then normalises (``normalize_polygon``). Builders are deterministic, so the same
parameters always give the same outline; named shapes call them with fixed parameters.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from shapely.geometry import Polygon
from shapely.geometry.base import BaseGeometry

from cagelearn.shapes.primitives import (
    annulus,
    arc,
    box,
    ellipse,
    polar_polygon,
    regular_polygon,
    stroke,
    union,
)

Params = dict[str, Any]
TAU = 2 * np.pi


@dataclass(frozen=True)
class Family:
    """A procedural family: ``sample(rng) -> params`` and ``build(**params) -> geometry``."""

    name: str
    description: str
    sample: Callable[[np.random.Generator], Params]
    build: Callable[..., BaseGeometry]

    def draw(self, rng: np.random.Generator) -> tuple[BaseGeometry, Params]:
        """Draw parameters from ``rng`` and build the (unnormalised) geometry."""
        params = self.sample(rng)
        return self.build(**params), params


# --- superformula -------------------------------------------------------------------------------


def superformula(
    m: int, n1: float, n2: float, n3: float, aspect: float, n_vertices: int = 256
) -> Polygon:
    """Gielis superformula outline ``r(phi)``, scaled to max radius 1, radii clipped at 0.2."""
    t = m * np.linspace(0.0, TAU, n_vertices, endpoint=False) / 4
    r = (np.abs(np.cos(t)) ** n2 + np.abs(np.sin(t) / aspect) ** n3) ** (-1 / n1)
    return polar_polygon(np.maximum(r / r.max(), 0.2))


def _sample_superformula(rng: np.random.Generator) -> Params:
    m = int(rng.integers(2, 9))
    n2 = rng.uniform(0.5, 4.0)
    closed_symmetric = m % 2 == 1  # odd m closes only with n2 == n3 and aspect 1
    symmetric = closed_symmetric or rng.random() < 0.5
    return {
        "m": m,
        "n1": rng.uniform(0.5, 5.0),
        "n2": n2,
        "n3": n2 if symmetric else rng.uniform(0.5, 4.0),
        "aspect": 1.0 if closed_symmetric else rng.uniform(0.7, 1.3),
    }


# --- star ----------------------------------------------------------------------------------------


def star(tips: ArrayLike, valleys: ArrayLike, rounding: float) -> BaseGeometry:
    """Star with tip radii ``tips`` ``(k,)`` between valley radii ``valleys`` ``(k,)``.

    Tips are rounded by a buffer of ``rounding`` (0 for sharp tips).
    """
    radii = np.column_stack([tips, valleys]).reshape(-1)
    outline = polar_polygon(radii, phase=np.pi / 2)
    return outline.buffer(rounding) if rounding > 0 else outline


def _sample_star(rng: np.random.Generator) -> Params:
    k = int(rng.integers(3, 10))
    inner = rng.uniform(0.3, 0.7)
    return {
        "tips": rng.uniform(0.8, 1.0, k),
        "valleys": inner * rng.uniform(0.85, 1.15, k),
        "rounding": rng.uniform(0.0, 0.1),
    }


# --- blob ----------------------------------------------------------------------------------------


def blob(amplitude: float, coefficients: ArrayLike, phases: ArrayLike) -> Polygon:
    """Fourier-perturbed circle ``r = 1 + amplitude * sum_k c_k cos(k phi + p_k) / sum|c_k|``.

    Harmonics start at ``k = 2``; the radius stays within ``1 +- amplitude``.
    """
    c = np.asarray(coefficients, dtype=np.float64)
    k = np.arange(2, 2 + c.size)
    phi = np.linspace(0.0, TAU, 128, endpoint=False)
    wave = c @ np.cos(np.outer(k, phi) + np.asarray(phases)[:, None])
    return polar_polygon(1 + amplitude * wave / np.sum(np.abs(c)))


def _sample_blob(rng: np.random.Generator) -> Params:
    n = int(rng.integers(2, 9))
    decay = rng.uniform(0.5, 1.5)
    return {
        "amplitude": rng.uniform(0.15, 0.5),
        "coefficients": rng.normal(0.0, 1.0, n) / np.arange(2, 2 + n) ** decay,
        "phases": rng.uniform(0.0, TAU, n),
    }


# --- hook ----------------------------------------------------------------------------------------


def hook(shaft_length: float, width: float, sweep: float, eye_radius: float) -> BaseGeometry:
    """J-hook: a shaft down the y axis curling about ``(1, 0)`` (radius 1) through ``sweep`` rad.

    ``eye_radius > 0`` adds a ring (hole radius ``eye_radius``) at the top of the shaft.
    """
    curl = arc((1.0, 0.0), 1.0, np.pi, np.pi + sweep)
    body = stroke(np.vstack([[0.0, shaft_length], curl]), width)
    if eye_radius <= 0:
        return body
    centre = (0.0, shaft_length + eye_radius + 0.75 * width)
    return union([body, annulus(centre, eye_radius, eye_radius + width)])


def _sample_hook(rng: np.random.Generator) -> Params:
    return {
        "shaft_length": rng.uniform(0.8, 2.5),
        "width": rng.uniform(0.25, 0.55),
        "sweep": rng.uniform(np.radians(150), np.radians(260)),
        "eye_radius": rng.uniform(0.25, 0.45) if rng.random() < 0.35 else 0.0,
    }


# --- profile -------------------------------------------------------------------------------------

PROFILE_LETTERS = ("L", "T", "U", "C", "H", "E", "F", "I", "Z")


def profile(letter: str, width: float, flange: float, web: float, lip: float = 0.0) -> BaseGeometry:
    """Structural profile shaped like ``letter`` (one of ``PROFILE_LETTERS``), height 1.

    ``flange``/``web``: thickness of horizontal/vertical bars; ``lip``: inward lips of a C.
    """
    w, f, h = web, flange, 1.0
    left, right = (0, 0, w, h), (width - w, 0, width, h)
    stem = (width / 2 - w / 2, 0, width / 2 + w / 2, h)
    top, bottom = (0, h - f, width, h), (0, 0, width, f)
    middle = (0, h / 2 - f / 2, width, h / 2 + f / 2)
    bars = {
        "L": [left, bottom],
        "T": [top, stem],
        "U": [left, right, bottom],
        "C": [left, right, bottom, (w, h - f, w + lip, h), (width - w - lip, h - f, width - w, h)],
        "H": [left, right, middle],
        "E": [left, top, middle, bottom],
        "F": [left, top, (0, h / 2 - f / 2, 0.75 * width, h / 2 + f / 2)],
        "I": [top, bottom, stem],
        "Z": [(0, h - f, width / 2 + w / 2, h), stem, (width / 2 - w / 2, 0, width, f)],
    }
    if letter not in bars:
        raise ValueError(f"profile letter must be one of {PROFILE_LETTERS}, got {letter!r}")
    return union(box(*b) for b in bars[letter])


def _sample_profile(rng: np.random.Generator) -> Params:
    letter = str(rng.choice(PROFILE_LETTERS))
    web = rng.uniform(0.12, 0.28)
    width = rng.uniform(2 * web + 0.35, 1.5)
    params: Params = {"letter": letter, "width": width, "web": web}
    params["flange"] = rng.uniform(0.12, 0.25)
    if letter == "C":
        params["lip"] = rng.uniform(0.15, 0.4) * (width - 2 * web)
    return params


# --- cross ---------------------------------------------------------------------------------------


def cross(
    arm_lengths: ArrayLike,
    arm_angles: ArrayLike,
    arm_width: float,
    hub_radius: float,
    round_caps: bool,
) -> BaseGeometry:
    """Arms of ``arm_width`` from the origin (lengths and directions ``(k,)``) around a hub disk."""
    arms = [
        stroke([(0.0, 0.0), (r * np.cos(a), r * np.sin(a))], arm_width, round_caps)
        for r, a in zip(np.asarray(arm_lengths), np.asarray(arm_angles), strict=True)
    ]
    return union([*arms, ellipse((0.0, 0.0), hub_radius, hub_radius)])


def _sample_cross(rng: np.random.Generator) -> Params:
    k = int(rng.choice([3, 4, 4, 4, 5, 6]))
    spacing = TAU / k
    return {
        "arm_lengths": rng.uniform(0.5, 1.0, k),
        "arm_angles": spacing * np.arange(k) + rng.uniform(-0.12, 0.12, k) * spacing,
        "arm_width": rng.uniform(0.18, 0.45),
        "hub_radius": rng.uniform(0.2, 0.45),
        "round_caps": bool(rng.random() < 0.5),
    }


# --- washer and c-ring --------------------------------------------------------------------------


def washer(
    sides: int, aspect: float, hole: float, hole_x: float = 0.0, hole_y: float = 0.0
) -> Polygon:
    """Plate with a round hole of radius ``hole`` at ``(hole_x, hole_y)``.

    The plate is an ellipse with semi-axes ``1, aspect`` (``sides == 0``) or a regular
    ``sides``-gon of circumradius 1 (a nut).
    """
    plate = ellipse((0, 0), 1.0, aspect) if sides == 0 else regular_polygon(sides, 1.0)
    bore = ellipse((hole_x, hole_y), hole, hole)
    return Polygon(plate.exterior.coords, [bore.exterior.coords])


def _sample_washer(rng: np.random.Generator) -> Params:
    sides = int(rng.choice([0, 0, 0, 4, 5, 6, 8]))
    aspect = rng.uniform(0.75, 1.0) if sides == 0 else 1.0
    inscribed = aspect if sides == 0 else np.cos(np.pi / sides)
    hole = rng.uniform(0.25, 1.0) * (inscribed - 0.15)
    offset = rng.uniform(0.0, 0.5) * (inscribed - 0.12 - hole)
    direction = rng.uniform(0.0, TAU)
    return {
        "sides": sides,
        "aspect": aspect,
        "hole": hole,
        "hole_x": offset * np.cos(direction),
        "hole_y": offset * np.sin(direction),
    }


def c_ring(gap: float, width: float, round_caps: bool) -> Polygon:
    """Ring of radius 1 and band ``width`` with a slot of ``gap`` rad centred on the +x axis."""
    return stroke(arc((0.0, 0.0), 1.0, gap / 2, TAU - gap / 2), width, round_caps)


def _sample_c_ring(rng: np.random.Generator) -> Params:
    width = rng.uniform(0.2, 0.6)
    round_caps = bool(rng.random() < 0.5)
    # round caps eat ``width`` of the slot's chord: keep at least 0.15 open
    min_gap = 2 * np.arcsin((width + 0.15) / 2) if round_caps else 0.3
    return {"gap": rng.uniform(min_gap, 1.8), "width": width, "round_caps": round_caps}


# --- dumbbell ------------------------------------------------------------------------------------


def dumbbell(
    centres: ArrayLike, radii: ArrayLike, aspects: ArrayLike, angles: ArrayLike, bar_width: float
) -> BaseGeometry:
    """Elliptic lobes (semi-axes ``r, r * aspect`` turned by ``angle``) at ``centres`` ``(k, 2)``
    joined in order by a bar of ``bar_width``."""
    c = np.asarray(centres, dtype=np.float64)
    lobes = [
        ellipse(p, r, r * q, a)
        for p, r, q, a in zip(
            c, np.asarray(radii), np.asarray(aspects), np.asarray(angles), strict=True
        )
    ]
    return union([*lobes, stroke(c, bar_width, round_caps=False)])


def _sample_dumbbell(rng: np.random.Generator) -> Params:
    k = int(rng.choice([2, 2, 3]))
    radii = rng.uniform(0.45, 0.8, k)
    aspects = rng.uniform(0.7, 1.0, k)
    centres = np.zeros((k, 2))
    heading = 0.0
    for j in range(1, k):
        heading += rng.uniform(-1.0, 1.0) if j > 1 else 0.0
        step = radii[j - 1] + radii[j] + rng.uniform(0.25, 0.8)
        centres[j] = centres[j - 1] + step * np.array([np.cos(heading), np.sin(heading)])
    extent = np.max(np.hypot(*(centres - centres.mean(0)).T) + radii)
    # the bar is at least 12 % of the overall radius but never wider than the slimmest lobe
    bar_width = max(rng.uniform(0.45, 0.85) * radii.min(), 0.12 * extent)
    return {
        "centres": centres,
        "radii": radii,
        "aspects": aspects,
        "angles": rng.uniform(0.0, np.pi, k),
        "bar_width": min(bar_width, 1.6 * np.min(radii * aspects)),
    }


# --- clench --------------------------------------------------------------------------------------


def clench(
    opening: float,
    jaw_width: float,
    lower_radius: float,
    lower_trim: float,
    tip_length: float,
    handle_length: float,
    handle_width: float,
) -> BaseGeometry:
    """Claw: two curved jaws meeting at ``(-1, 0)`` with a mouth on the +x side.

    The upper jaw is the arc of radius 1 about the origin from angle pi to ``opening``; the lower
    one has radius ``lower_radius`` and ends ``lower_trim`` rad earlier. Both end in tips of
    ``tip_length`` pointing inward; a handle of ``handle_length`` (0: none) sticks out to -x.
    """
    lower_centre = np.array([lower_radius - 1.0, 0.0])
    upper = arc((0.0, 0.0), 1.0, np.pi, opening)
    lower = arc(lower_centre, lower_radius, np.pi, TAU - opening - lower_trim)
    tip_u = upper[-1] * (1 - tip_length)
    tip_l = lower[-1] + tip_length * (lower_centre - lower[-1]) / lower_radius
    jaws = stroke(np.vstack([tip_u, upper[::-1], lower[1:], tip_l]), jaw_width)
    if handle_length <= 0:
        return jaws
    handle = stroke([(-1.0, 0.0), (-1.0 - handle_length, 0.0)], handle_width, round_caps=False)
    return union([jaws, handle])


def _sample_clench(rng: np.random.Generator) -> Params:
    return {
        "opening": rng.uniform(0.35, 0.9),
        "jaw_width": rng.uniform(0.18, 0.35),
        "lower_radius": rng.uniform(0.75, 1.0),
        "lower_trim": rng.uniform(0.0, 0.5),
        "tip_length": rng.uniform(0.1, 0.4),
        "handle_length": rng.uniform(0.3, 1.0) if rng.random() < 0.5 else 0.0,
        "handle_width": rng.uniform(0.3, 0.6),
    }


# --- cone ----------------------------------------------------------------------------------------


def cone(
    apex_width: float,
    height: float,
    flange_width: float = 0.0,
    flange_height: float = 0.0,
    scoop_radius: float = 0.0,
) -> BaseGeometry:
    """Trapezoid from base width 1 at ``y = 0`` to ``apex_width`` at ``y = height``.

    ``flange_width > 0`` puts a foot plate (traffic cone) under the base; ``scoop_radius > 0``
    a disk on it (ice-cream cone).
    """
    parts: list[BaseGeometry] = [
        Polygon([(-0.5, 0), (0.5, 0), (apex_width / 2, height), (-apex_width / 2, height)])
    ]
    if flange_width > 0:
        parts.append(box(-flange_width / 2, -flange_height, flange_width / 2, 0.0))
    if scoop_radius > 0:
        parts.append(ellipse((0.0, -0.4 * scoop_radius), scoop_radius, scoop_radius))
    return union(parts)


def _sample_cone(rng: np.random.Generator) -> Params:
    params: Params = {"apex_width": rng.uniform(0.0, 0.5), "height": rng.uniform(0.6, 2.0)}
    variant = rng.random()
    if variant < 0.35:
        params |= {"flange_width": rng.uniform(1.2, 1.6), "flange_height": rng.uniform(0.08, 0.2)}
    elif variant < 0.6:
        params["scoop_radius"] = rng.uniform(0.5, 0.7)
    return params


# --- sector --------------------------------------------------------------------------------------


def sector(angle: float) -> Polygon:
    """Circular sector of radius 1 spanning ``angle`` rad (thin wedge ... pac-man)."""
    rim = arc((0.0, 0.0), 1.0, (TAU - angle) / 2, (TAU + angle) / 2)
    return Polygon(np.vstack([[0.0, 0.0], rim]))


def _sample_sector(rng: np.random.Generator) -> Params:
    return {"angle": rng.uniform(0.6, TAU - 0.3)}


# --- balloon animal ------------------------------------------------------------------------------


def balloon(nodes: ArrayLike, parents: ArrayLike, thickness: ArrayLike) -> BaseGeometry:
    """Chain/tree of ellipses: segment ``s`` joins ``nodes[parents[s]]`` to ``nodes[s + 1]``.

    Each segment is an ellipse overshooting its end nodes by 30 % with semi-minor axis
    ``thickness[s]``, so neighbouring balloons overlap at their shared node.
    """
    p = np.asarray(nodes, dtype=np.float64)
    pieces = []
    for s, (parent, b) in enumerate(zip(np.asarray(parents), np.asarray(thickness), strict=True)):
        start, end = p[parent], p[s + 1]
        d = end - start
        a = 0.65 * np.hypot(*d)
        pieces.append(ellipse((start + end) / 2, a, min(b, 0.9 * a), np.arctan2(d[1], d[0])))
    return union(pieces)


def _sample_balloon(rng: np.random.Generator) -> Params:
    n = int(rng.integers(3, 9))
    nodes = np.zeros((n + 1, 2))
    headings = np.zeros(n + 1)
    parents = np.zeros(n, dtype=np.int64)
    headings[0] = rng.uniform(0.0, TAU)
    for s in range(n):
        parent = s if rng.random() < 0.6 else int(rng.integers(0, s + 1))
        heading = headings[parent] + rng.uniform(-1.3, 1.3)
        nodes[s + 1] = nodes[parent] + rng.uniform(0.6, 1.1) * np.array(
            [np.cos(heading), np.sin(heading)]
        )
        parents[s], headings[s + 1] = parent, heading
    return {"nodes": nodes, "parents": parents, "thickness": rng.uniform(0.2, 0.4, n)}


# --- key -----------------------------------------------------------------------------------------


def key(
    head_radius: float,
    hole_radius: float,
    shaft_length: float,
    shaft_width: float,
    teeth: ArrayLike,
) -> BaseGeometry:
    """Key: round head at the origin (with a hole of ``hole_radius``, 0: none), a shaft along +x
    and teeth below it; ``teeth`` ``(k, 3)`` holds position along the shaft, width, depth."""
    start, end = 0.9 * head_radius, head_radius + shaft_length
    parts = [
        ellipse((0.0, 0.0), head_radius, head_radius),
        box(start, -shaft_width / 2, end, shaft_width / 2),
        *(
            box(min(x - w / 2, end - w), -shaft_width / 2 - d, min(x + w / 2, end), 0.0)
            for x, w, d in np.asarray(teeth, dtype=np.float64).reshape(-1, 3)
        ),
    ]
    shape = union(parts)
    if hole_radius > 0:
        shape = shape.difference(ellipse((0.0, 0.0), hole_radius, hole_radius))
    return shape


def _sample_key(rng: np.random.Generator) -> Params:
    head = rng.uniform(0.35, 0.6)
    shaft_length = rng.uniform(1.0, 1.8)
    k = int(rng.integers(1, 5))
    position = head + shaft_length * rng.uniform(0.4, 1.0, k)
    teeth = np.column_stack([position, rng.uniform(0.15, 0.3, k), rng.uniform(0.12, 0.35, k)])
    return {
        "head_radius": head,
        "hole_radius": rng.uniform(0.3, 0.6) * head if rng.random() < 0.75 else 0.0,
        "shaft_length": shaft_length,
        "shaft_width": rng.uniform(0.2, 0.35),
        "teeth": teeth,
    }


# --- lathe (bodies of revolution) ----------------------------------------------------------------


def lathe(height: float, knots: ArrayLike, n_rows: int = 64) -> Polygon:
    """Silhouette of a body of revolution (bottle, vase, pin, hourglass) along the y axis.

    The half width passes through ``knots`` ``(k,)`` (all > 0) at evenly spaced heights in
    ``[0, height]``, joined by cosine ease-in-out segments (smooth, no overshoot), and is rounded
    off at both ends.
    """
    k = np.asarray(knots, dtype=np.float64)
    t = (np.arange(n_rows) + 0.5) / n_rows
    segment = np.minimum((t * (k.size - 1)).astype(np.int64), k.size - 2)
    ease = (1 - np.cos(np.pi * (t * (k.size - 1) - segment))) / 2
    half = k[segment] + (k[segment + 1] - k[segment]) * ease
    half = half * (1 - np.abs(2 * t - 1) ** 10) ** 0.3
    y = height * t
    return Polygon(np.vstack([np.column_stack([half, y]), np.column_stack([-half, y])[::-1]]))


def _sample_lathe(rng: np.random.Generator) -> Params:
    return {"height": rng.uniform(0.8, 2.5), "knots": rng.uniform(0.15, 0.5, rng.integers(3, 8))}


FAMILIES: dict[str, Family] = {
    f.name: f
    for f in (
        Family(
            "superformula",
            "Gielis superformula: smooth or spiky lobed outlines",
            _sample_superformula,
            superformula,
        ),
        Family("star", "star polygons with 3-9 tips, optionally rounded", _sample_star, star),
        Family("blob", "smooth random blobs (Fourier-perturbed circles)", _sample_blob, blob),
        Family("hook", "J-hooks: shaft plus curl, sometimes an eye at the top", _sample_hook, hook),
        Family(
            "profile", "L/T/U/C/H/E/F/I/Z structural profiles from bars", _sample_profile, profile
        ),
        Family("cross", "crosses and plus signs with 3-6 arms around a hub", _sample_cross, cross),
        Family("washer", "round, oval or polygonal plates with a hole", _sample_washer, washer),
        Family("c_ring", "rings with a slot (C-rings)", _sample_c_ring, c_ring),
        Family("dumbbell", "2-3 elliptic lobes joined by narrow bars", _sample_dumbbell, dumbbell),
        Family(
            "clench",
            "claws: two curved jaws with inward tips, optional handle",
            _sample_clench,
            clench,
        ),
        Family(
            "cone",
            "cones and wedges: trapezoids, traffic cones, ice-cream cones",
            _sample_cone,
            cone,
        ),
        Family(
            "sector", "circular sectors from thin wedges to pac-man shapes", _sample_sector, sector
        ),
        Family(
            "balloon",
            "balloon animals: chains and trees of overlapping ellipses",
            _sample_balloon,
            balloon,
        ),
        Family("key", "keys: ring head, shaft and teeth", _sample_key, key),
        Family(
            "lathe", "bodies of revolution: bottles, vases, pins, hourglasses", _sample_lathe, lathe
        ),
    )
}
"""The procedural families by name, in library order."""


def describe_params(params: Params) -> str:
    """``k=v,...`` of the scalar parameters (floats to 3 significant digits), arrays as ``k[n]``."""
    items = []
    for name, value in params.items():
        if isinstance(value, np.ndarray):
            items.append(f"{name}[{len(value)}]")
        elif isinstance(value, float):
            items.append(f"{name}={value:.3g}")
        else:
            items.append(f"{name}={value}")
    return ",".join(items)
