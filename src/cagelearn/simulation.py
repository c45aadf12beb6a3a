"""Random shaking of caging tools in pymunk (paper Sec. 8.3.1, Fig. 16): time until the object
escapes.

The object is a dynamic pymunk body made of its disks (density ``density`` per unit area, no
gravity: a top view); each caging tool is a kinematic body of its disks. Every ``alpha``
seconds the tools take a step ``S`` drawn uniformly from :data:`RANDOM_STEPS` (times ``step``
workspace units) and move by it at constant velocity over the next ``alpha`` seconds, so they
push the object and drag it by friction. By default all tools take the same step (the paper's
one random walk ``X_n`` of the tools: the formation shakes rigidly and the object escapes
through its gates); ``independent=True`` gives every tool its own walk (the formation
deforms). The simulation stops at ``t_max``.

Escape tests (``ShakeParams.escape_test``, :data:`ESCAPE_TESTS`):

* ``"hull"`` (the default, used by ``task=escape``): the object's centre of mass lies outside
  the convex hull of all tool disk centres. A non-convex object (a claw, a hook) can pass this
  while it is still caged, its centre of mass beside a tool it wraps.
* ``"separated"``: the escape region of the rrt labeller (Alg. 1, ``cagelearn.caging.rrt``)
  with the object's centre of mass as its reference point: its distance from the centroid ``c``
  of the tool disk centres exceeds ``max_j(|q_j - c| + rho_j) + reach``, ``reach`` the largest
  ``|p_i - cog| + r_i`` of the object's disks. The object's bounding circle then lies outside
  the tools' bounding circle: no object disk touches a tool or lies inside their hull. It
  implies "hull", so it fires at the same time or later.

:func:`shake_trial` runs one trial and records when every test fired, the deepest overlap of an
object disk and a tool disk (physics penetration, e.g. tunnelling through a tool) and, if asked,
the scene at the start, at each escape and at the deepest overlap.

Deterministic: the steps come from the generator passed in, and pymunk (Chipmunk 2D) gives the
same trajectory for the same operations.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pymunk
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import ConvexHull, QhullError

from cagelearn.geometry import Disks, as_disks

RANDOM_STEPS: NDArray[np.float64] = np.array(
    [(1, 0), (0, 1), (1, 1), (-1, 0), (0, -1), (-1, -1)], dtype=np.float64
)
"""The random walk's steps (paper Sec. 8.3.1), drawn with equal probability."""

ESCAPE_TESTS: tuple[str, ...] = ("hull", "separated")
"""The escape tests (module docstring): centre of mass outside the tools' hull; object clear of
the tools' bounding circle (the rrt labeller's escape region)."""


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
        escape_test: when the object has escaped, one of :data:`ESCAPE_TESTS` (module
            docstring): ``"hull"`` (default) or the stricter ``"separated"``.
    """

    alpha: float = 0.05
    step: float = 1.0
    t_max: float = 5.0
    substeps: int = 5
    damping: float = 0.2
    friction: float = 0.6
    density: float = 1.0
    independent: bool = False
    escape_test: str = "hull"

    def __post_init__(self) -> None:
        if self.escape_test not in ESCAPE_TESTS:
            raise ValueError(f"ShakeParams.escape_test must be one of {ESCAPE_TESTS}, "
                             f"got {self.escape_test!r}")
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


def penetration(object_disks: Disks, tool_disks: Disks) -> tuple[float, float]:
    """The deepest overlap of an object disk and a tool disk (``(N, 3)``, ``(M, 3)``): its depth
    ``max(0, r_i + rho_j - |p_i - q_j|)`` in workspace units, and the largest depth relative to
    the smaller radius of its pair (1: the smaller disk's centre reached the other's rim; 2: it
    went all the way in). 0 and 0 when no disks overlap."""
    gap = np.hypot(object_disks[:, None, 0] - tool_disks[None, :, 0],
                   object_disks[:, None, 1] - tool_disks[None, :, 1])
    overlap = object_disks[:, None, 2] + tool_disks[None, :, 2] - gap
    smaller = np.minimum(object_disks[:, None, 2], tool_disks[None, :, 2])
    return max(0.0, float(overlap.max())), max(0.0, float((overlap / smaller).max()))


@dataclass(frozen=True, eq=False)
class Scene:
    """The simulated scene at one moment.

    Attributes:
        t: seconds since the start.
        object_disks: ``(N, 3)`` object disks, world coordinates.
        tool_disks: one ``(n_k, 3)`` disk array per tool, world coordinates.
        offset: ``(2,)`` how far the tools have moved since the start (their mean
            displacement), workspace units: subtract it to see the scene in the tools' frame.
    """

    t: float
    object_disks: Disks
    tool_disks: list[Disks]
    offset: NDArray[np.float64]

    def in_tools_frame(self) -> tuple[Disks, Disks]:
        """Object disks ``(N, 3)`` and all tool disks ``(M, 3)`` shifted by ``-offset``."""
        shift = np.array([*self.offset, 0.0])
        return self.object_disks - shift, np.concatenate(self.tool_disks) - shift


@dataclass(frozen=True, eq=False)
class TrialRecord:
    """One shaking trial (:func:`shake_trial`).

    Attributes:
        escape_s: per escape test asked for, seconds until it first fired (``t_max`` if never).
        penetration: per test, the deepest object-tool disk overlap (units, :func:`penetration`)
            from the start until the test fired (or ``t_max``); NaN if not measured.
        relative_penetration: the same, relative to the smaller radius of the pair.
        scenes: with ``snapshots``: ``"start"``, each test that fired, ``"deepest"`` (the
            deepest overlap over the whole trial), else empty.
        path: with ``snapshots``: ``(T, 3)`` rows ``(t, x, y)``: the object's centre of mass
            (tools' frame) at the start and after every physics step, else None.
    """

    escape_s: dict[str, float]
    penetration: dict[str, float]
    relative_penetration: dict[str, float]
    scenes: dict[str, Scene] = field(default_factory=dict)
    path: NDArray[np.float64] | None = None


class _Monitor:
    """Watches a running trial after every physics step: escape tests, overlap, snapshots."""

    def __init__(
        self, obj: Disks, tool_disks: list[Disks], body: pymunk.Body, tools: list[pymunk.Body],
        tests: Sequence[str], measure: bool, snapshots: bool, rigid: bool,
    ) -> None:
        self.obj, self.tool_disks, self.body, self.tools = obj, tool_disks, body, tools
        self.tests, self.snapshots = list(tests), snapshots
        self.measure = measure or snapshots
        self.cog = body.center_of_gravity
        self.corners = [(hull_vertices(d[:, :2]) - np.array(b.position)).tolist()
                        for d, b in zip(tool_disks, tools, strict=True)]
        self.tool_local = np.concatenate([d - [*b.position, 0.0]
                                          for d, b in zip(tool_disks, tools, strict=True)])
        self.tool_of = np.repeat(np.arange(len(tools)), [len(d) for d in tool_disks])
        self.start = np.array([b.position for b in tools])
        centre = np.array(self.cog)
        self.reach = float(np.max(np.hypot(*(obj[:, :2] - centre).T) + obj[:, 2]))
        # the tools' bounding circle (separated test): its centre follows the tools; a rigid
        # formation (all tools on one walk) keeps its radius, so it is computed once
        self.rigid = rigid
        all_tools = np.concatenate(tool_disks)
        self.centroid = all_tools[:, :2].mean(axis=0).tolist()
        self.extent = self._extent(np.array(self.centroid), all_tools)
        self.fired: dict[str, float] = {}
        self.depth, self.relative = 0.0, 0.0
        self.depth_at: dict[str, float] = {}
        self.relative_at: dict[str, float] = {}
        self.scenes: dict[str, Scene] = {}
        self.path: list[NDArray[np.float64]] = []

    @staticmethod
    def _extent(c: NDArray[np.float64], tools: Disks) -> float:
        """The radius of the tools' bounding circle about ``c`` (units)."""
        return float(np.max(np.hypot(*(tools[:, :2] - c).T) + tools[:, 2]))

    def _separated(self, centre: tuple[float, float]) -> bool:
        """The separated test: the object's bounding circle (about its centre of mass
        ``centre``) lies outside the tools' (about the mean tool disk centre)."""
        if self.rigid:  # the formation moves as its first tool does
            x, y = self.tools[0].position
            cx = self.centroid[0] + x - self.start[0, 0]
            cy = self.centroid[1] + y - self.start[0, 1]
            extent = self.extent
        else:
            positions = np.array([b.position for b in self.tools])
            tools = self.tool_local.copy()
            tools[:, :2] += positions[self.tool_of]
            cx, cy = tools[:, :2].mean(axis=0)
            extent = self._extent(np.array([cx, cy]), tools)
        return math.hypot(centre[0] - cx, centre[1] - cy) > extent + self.reach

    def _world(self) -> tuple[Disks, Disks, NDArray[np.float64]]:
        """Object disks, tool disks (world) and the tools' mean displacement."""
        positions = np.array([b.position for b in self.tools])
        tools = self.tool_local.copy()
        tools[:, :2] += positions[self.tool_of]
        c, s = math.cos(self.body.angle), math.sin(self.body.angle)
        x, y = self.body.position
        obj = self.obj.copy()
        obj[:, 0] = c * self.obj[:, 0] - s * self.obj[:, 1] + x
        obj[:, 1] = s * self.obj[:, 0] + c * self.obj[:, 1] + y
        return obj, tools, (positions - self.start).mean(axis=0)

    def _scene(self, t: float, obj: Disks, tools: Disks, offset: NDArray[np.float64]) -> Scene:
        parts = np.split(tools, np.cumsum([len(d) for d in self.tool_disks])[:-1])
        return Scene(t, obj, parts, offset)

    def observe(self, t: float) -> bool:
        """Check the scene at time ``t`` (s; 0: the start, no escape test); True once every
        test has fired."""
        centre = tuple(self.body.local_to_world(self.cog))
        scene: Scene | None = None
        if self.measure:
            obj, tools, offset = self._world()
            if self.snapshots:
                scene = self._scene(t, obj, tools, offset)
                self.path.append(np.array([t, centre[0] - offset[0], centre[1] - offset[1]]))
                if t == 0.0:
                    self.scenes["start"] = scene
            if self.measure:
                depth, relative = penetration(obj, tools)
                if scene is not None and (t == 0.0 or depth > self.depth):
                    self.scenes["deepest"] = scene
                self.depth, self.relative = max(self.depth, depth), max(self.relative, relative)
        if t == 0.0:
            return False
        for test in self.tests:
            if test in self.fired:
                continue
            if test == "hull":
                points = [(tx + x, ty + y) for tool, pts in zip(self.tools, self.corners,
                                                                 strict=True)
                          for tx, ty in [tool.position] for x, y in pts]
                escaped = outside_hull(centre, points)
            else:
                escaped = self._separated(centre)
            if escaped:
                self.fired[test] = t
                self.depth_at[test], self.relative_at[test] = self.depth, self.relative
                if scene is not None:
                    self.scenes[test] = scene
        return len(self.fired) == len(self.tests)

    def record(self, t_max: float) -> TrialRecord:
        nan = float("nan")
        return TrialRecord(
            escape_s={k: self.fired.get(k, t_max) for k in self.tests},
            penetration={k: self.depth_at.get(k, self.depth) if self.measure else nan
                         for k in self.tests},
            relative_penetration={k: self.relative_at.get(k, self.relative) if self.measure
                                  else nan for k in self.tests},
            scenes=self.scenes,
            path=np.array(self.path) if self.snapshots else None,
        )


def shake_trial(
    object_disks: ArrayLike,
    tools: Sequence[ArrayLike],
    params: ShakeParams,
    rng: np.random.Generator,
    tests: Sequence[str] = ESCAPE_TESTS,
    measure: bool = True,
    snapshots: bool = False,
) -> TrialRecord:
    """One trial: shake ``tools`` (one ``(n_k, 3)`` disk array each) around the object (disks
    ``(N, 3)`` at its pose) until every escape test in ``tests`` has fired or ``params.t_max``.

    ``measure``: record the deepest object-tool overlap (:func:`penetration`, checked after
    every physics step); ``snapshots``: also the scenes and the object's path (for figures).
    The physics does not depend on ``tests``, ``measure`` or ``snapshots``, so the same ``rng``
    state gives the same trajectory and the same escape times for any of them.
    """
    obj = as_disks(object_disks, "object_disks")
    tool_disks = [as_disks(t, f"tools[{k}]") for k, t in enumerate(tools)]
    if not tool_disks:
        raise ValueError("tools is empty: at least one caging tool is needed")
    unknown = sorted(set(tests) - set(ESCAPE_TESTS))
    if unknown or not tests:
        raise ValueError(f"tests must be a non-empty subset of {ESCAPE_TESTS}, got {tests!r}")
    space = pymunk.Space()
    space.gravity = (0.0, 0.0)
    space.damping = params.damping
    body, shapes = _object_body(obj, params)
    space.add(body, *shapes)
    bodies = []
    for disks in tool_disks:
        tool, tool_shapes = _tool_body(disks, params)
        space.add(tool, *tool_shapes)
        bodies.append(tool)
    monitor = _Monitor(obj, tool_disks, body, bodies, tests, measure, snapshots,
                       rigid=not params.independent or len(bodies) == 1)
    if measure or snapshots:
        monitor.observe(0.0)
    dt = params.alpha / params.substeps
    for i in range(int(np.ceil(params.t_max / dt - 1e-9))):
        if i % params.substeps == 0:
            draws = rng.integers(len(RANDOM_STEPS), size=len(bodies) if params.independent else 1)
            velocities = RANDOM_STEPS[np.resize(draws, len(bodies))]
            for tool, (vx, vy) in zip(bodies, velocities * (params.step / params.alpha),
                                      strict=True):
                tool.velocity = (float(vx), float(vy))
        space.step(dt)
        if monitor.observe(min((i + 1) * dt, params.t_max)):
            break
    return monitor.record(params.t_max)


def escape_time(
    object_disks: ArrayLike,
    tools: Sequence[ArrayLike],
    params: ShakeParams,
    rng: np.random.Generator,
) -> float:
    """Seconds until the object (disks ``(N, 3)`` at its pose) escapes the shaken ``tools`` (one
    ``(n_k, 3)`` disk array per tool) by ``params.escape_test``; ``params.t_max`` if it does not
    escape by then."""
    test = params.escape_test
    return shake_trial(object_disks, tools, params, rng, tests=(test,),
                       measure=False).escape_s[test]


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
