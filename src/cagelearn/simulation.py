"""Random shaking of caging tools in pymunk (paper Sec. 8.3.1, Fig. 16): time until the object
escapes.

The object is a dynamic pymunk body made of its disks (density ``density`` per unit area, no
gravity: a top view); each caging tool is a kinematic body of its disks. Every ``alpha``
seconds the tools take a step ``S`` drawn uniformly from :data:`RANDOM_STEPS` (times ``step``
workspace units) and move by it at constant velocity over the next ``alpha`` seconds, so they
push the object and drag it by friction. By default all tools take the same step (the paper's
one random walk ``X_n`` of the tools: the formation shakes rigidly and the object escapes
through its gates); ``independent=True`` gives every tool its own walk (the formation
deforms). The object has escaped once its centre of mass lies outside the convex hull of all
tool disk centres; the simulation stops at ``t_max``.

Deterministic: the steps come from the generator passed in, and pymunk (Chipmunk 2D) gives the
same trajectory for the same operations.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pymunk
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import ConvexHull, QhullError

from cagelearn.geometry import Disks, as_disks

RANDOM_STEPS: NDArray[np.float64] = np.array(
    [(1, 0), (0, 1), (1, 1), (-1, 0), (0, -1), (-1, -1)], dtype=np.float64
)
"""The random walk's steps (paper Sec. 8.3.1), drawn with equal probability."""


@dataclass(frozen=True)
class ShakeParams:
    """Parameters of the random-shaking simulation.

    Attributes:
        alpha: stride: seconds between random steps (the paper's 0.05 s).
        step: length of a unit step ``(1, 0)``, workspace units.
        t_max: cut-off, seconds; a trial that has not escaped by then reports ``t_max``.
        substeps: physics steps per stride (escape is checked after each).
        damping: fraction of the object's velocity kept after one second of free motion.
        friction: Coulomb friction coefficient of object and tools (pymunk multiplies them).
        density: object mass per unit area.
        independent: every tool draws its own step (default: one step for all tools).
    """

    alpha: float = 0.05
    step: float = 1.0
    t_max: float = 5.0
    substeps: int = 5
    damping: float = 0.2
    friction: float = 0.6
    density: float = 1.0
    independent: bool = False

    def __post_init__(self) -> None:
        for name in ("alpha", "step", "t_max", "density"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"ShakeParams.{name} must be a finite number > 0, got {value!r}")
        if not isinstance(self.substeps, int) or self.substeps < 1:
            raise ValueError(f"ShakeParams.substeps must be a positive int, got {self.substeps!r}")
        if not 0 <= self.damping <= 1:
            raise ValueError(f"ShakeParams.damping must lie in [0, 1], got {self.damping!r}")
        if not self.friction >= 0:
            raise ValueError(f"ShakeParams.friction must be >= 0, got {self.friction!r}")


def outside_hull(point: tuple[float, float], points: Sequence[tuple[float, float]]) -> bool:
    """Whether ``point`` lies outside the convex hull of ``points`` (at least one): seen from
    ``point`` the others leave an angular gap wider than pi. Plain Python: it runs after every
    physics step on a handful of points."""
    px, py = point
    angles = sorted(math.atan2(y - py, x - px) for x, y in points)
    gaps = [b - a for a, b in itertools.pairwise(angles)]
    gaps.append(angles[0] + 2 * math.pi - angles[-1])
    return max(gaps) > math.pi


def hull_vertices(centres: NDArray[np.float64]) -> NDArray[np.float64]:
    """The vertices ``(V, 2)`` of the convex hull of ``centres`` ``(P, 2)``: a tool's disk
    centres, whose hull is all the escape test needs (collinear centres: the two ends)."""
    if len(centres) >= 3:
        try:
            return centres[ConvexHull(centres).vertices]
        except QhullError:  # collinear (a line of disks)
            pass
    axis = centres[-1] - centres[0]
    proj = centres @ axis
    return centres[[int(np.argmin(proj)), int(np.argmax(proj))]]


def object_centre(disks: Disks) -> NDArray[np.float64]:
    """The object's centre of mass ``(2,)``: the disks' area-weighted mean centre (the body's
    centre in the simulation; overlaps count twice)."""
    areas = disks[:, 2] ** 2
    return (areas[:, None] * disks[:, :2]).sum(axis=0) / areas.sum()


def starts_inside(object_disks: ArrayLike, tools: Sequence[ArrayLike]) -> bool:
    """Whether the object's centre lies inside the convex hull of the tool disk centres at the
    start (else the escape test fires at once)."""
    obj = as_disks(object_disks, "object_disks")
    centres = np.concatenate([as_disks(t, "tool disks")[:, :2] for t in tools])
    return not outside_hull(tuple(object_centre(obj)), centres.tolist())


def _object_body(disks: Disks, params: ShakeParams) -> tuple[pymunk.Body, list[pymunk.Circle]]:
    """The object as one dynamic body (its origin at the scene origin) and its circles."""
    masses = params.density * np.pi * disks[:, 2] ** 2
    centre = object_centre(disks)
    moment = sum(
        pymunk.moment_for_circle(float(m), 0.0, float(r), (float(x - centre[0]),
                                                           float(y - centre[1])))
        for m, (x, y, r) in zip(masses, disks, strict=True)
    )
    body = pymunk.Body(float(masses.sum()), float(moment))
    body.center_of_gravity = (float(centre[0]), float(centre[1]))
    shapes = [pymunk.Circle(body, float(r), (float(x), float(y))) for x, y, r in disks]
    for shape in shapes:
        shape.friction, shape.elasticity = params.friction, 0.0
    return body, shapes


def _tool_body(disks: Disks, params: ShakeParams) -> tuple[pymunk.Body, list[pymunk.Circle]]:
    """One tool as a kinematic body at the mean of its disk centres, and its circles."""
    ref = disks[:, :2].mean(axis=0)
    body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
    body.position = (float(ref[0]), float(ref[1]))
    shapes = [pymunk.Circle(body, float(r), (float(x - ref[0]), float(y - ref[1])))
              for x, y, r in disks]
    for shape in shapes:
        shape.friction, shape.elasticity = params.friction, 0.0
    return body, shapes


def escape_time(
    object_disks: ArrayLike,
    tools: Sequence[ArrayLike],
    params: ShakeParams,
    rng: np.random.Generator,
) -> float:
    """Seconds until the object (disks ``(N, 3)`` at its pose) escapes the shaken ``tools`` (one
    ``(n_k, 3)`` disk array per tool); ``params.t_max`` if it does not escape by then."""
    obj = as_disks(object_disks, "object_disks")
    tool_disks = [as_disks(t, f"tools[{k}]") for k, t in enumerate(tools)]
    if not tool_disks:
        raise ValueError("tools is empty: at least one caging tool is needed")
    space = pymunk.Space()
    space.gravity = (0.0, 0.0)
    space.damping = params.damping
    body, shapes = _object_body(obj, params)
    space.add(body, *shapes)
    bodies, corners = [], []
    for disks in tool_disks:
        tool, tool_shapes = _tool_body(disks, params)
        space.add(tool, *tool_shapes)
        bodies.append(tool)
        corners.append((hull_vertices(disks[:, :2]) - np.array(tool.position)).tolist())
    dt = params.alpha / params.substeps
    cog = body.center_of_gravity
    for i in range(int(np.ceil(params.t_max / dt - 1e-9))):
        if i % params.substeps == 0:
            draws = rng.integers(len(RANDOM_STEPS), size=len(bodies) if params.independent else 1)
            velocities = RANDOM_STEPS[np.resize(draws, len(bodies))]
            for tool, (vx, vy) in zip(bodies, velocities * (params.step / params.alpha),
                                      strict=True):
                tool.velocity = (float(vx), float(vy))
        space.step(dt)
        points = [(tx + x, ty + y) for tool, pts in zip(bodies, corners, strict=True)
                  for tx, ty in [tool.position] for x, y in pts]
        if outside_hull(tuple(body.local_to_world(cog)), points):
            return min((i + 1) * dt, params.t_max)
    return params.t_max


def escape_times(
    object_disks: ArrayLike,
    tools: Sequence[ArrayLike],
    params: ShakeParams,
    seeds: Sequence[int | Sequence[int]],
) -> NDArray[np.float64]:
    """Escape time (s) of one trial per seed, trial ``k`` drawing its steps from
    ``numpy.random.default_rng(seeds[k])``."""
    return np.array(
        [escape_time(object_disks, tools, params, np.random.default_rng(s)) for s in seeds]
    )
