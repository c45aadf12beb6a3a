"""One shaking trial (paper Sec. 8.3.1, Fig. 16): the tools' random walk, watched by the escape
tests, with the simulation's own error (the deepest overlap of bodies) beside every figure.

Every ``alpha`` seconds the tools take a step ``S`` drawn uniformly from :data:`RANDOM_STEPS`
(times ``step`` workspace units) and move by it at constant velocity over the next ``alpha``
seconds, so they push the object and drag it by friction. By default all tools take the same
step (the paper's one random walk ``X_n``: the formation shakes rigidly and the object escapes
through its gates); ``independent=True`` gives every tool its own walk.

Escape tests (``ShakeParams.escape_test``, :data:`ESCAPE_TESTS`), checked after every physics
step:

* ``"hull"``: the object's centre of mass lies outside the convex hull of all tool disk centres.
  A non-convex object (a claw, a hook) can pass this while still caged.
* ``"literal"``: the paper's wording, "the object is located outside of the convex hull of the
  caging tools": every object disk lies outside the convex hull of the tool disks (the hull of
  the centres grown by the largest tool radius: exact for tools of one radius, the default).
* ``"separated"``: the escape region of the rrt labeller (Alg. 1): the object's bounding circle
  (about its centre of mass) lies outside the tools' bounding circle (about the mean tool disk
  centre). It implies ``"literal"``.

Deterministic: the steps come from the generator passed in, and the engines give the same
trajectory for the same operations.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cagelearn.geometry import Disks, as_disks
from cagelearn.simulation.contacts import _hull_distance, hull_vertices, object_centre, scene_checks
from cagelearn.simulation.engines import PhysicsWorld, make_world
from cagelearn.simulation.params import (
    ESCAPE_TESTS,
    RANDOM_STEPS,
    ShakeParams,
    physics_substeps,
)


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
        penetration: per test, the deepest object-tool disk overlap (units,
            :func:`~cagelearn.simulation.contacts.penetration`) from the start until the test
            fired (or ``t_max``).
        relative_penetration: the same, relative to the smaller radius of the pair.
        deepest_relative: the deepest relative overlap over the whole trial.
        sound: ``deepest_relative`` is within ``params.overlap_tolerance``.
        substeps: physics steps per stride that ran.
        scenes: with ``snapshots``: ``"start"``, each test that fired, ``"deepest"`` (the
            deepest overlap over the whole trial), else empty.
        path: with ``snapshots``: ``(T, 3)`` rows ``(t, x, y)``: the object's centre of mass
            (tools' frame) at the start and after every physics step, else None.
    """

    escape_s: dict[str, float]
    penetration: dict[str, float]
    relative_penetration: dict[str, float]
    deepest_relative: float
    sound: bool
    substeps: int
    scenes: dict[str, Scene] = field(default_factory=dict)
    path: NDArray[np.float64] | None = None


class _Monitor:
    """Watches a running trial after every physics step: escape tests, overlap, snapshots."""

    def __init__(self, obj: Disks, tool_disks: list[Disks], world: PhysicsWorld,
                 tests: Sequence[str], snapshots: bool, rigid: bool) -> None:
        self.obj, self.tool_disks, self.world = obj, tool_disks, world
        self.tests, self.snapshots, self.rigid = list(tests), snapshots, rigid
        self.cog = object_centre(obj)
        self.tools0 = np.ascontiguousarray(np.concatenate(tool_disks))
        self.start = world.tool_positions()
        self.tool_local = self.tools0.copy()
        self.tool_of = np.repeat(np.arange(len(tool_disks)), [len(d) for d in tool_disks])
        self.tool_local[:, :2] -= self.start[self.tool_of]
        self.hull0 = np.ascontiguousarray(hull_vertices(self.tools0[:, :2]))
        self.hull_radius = float(self.tools0[:, 2].max())
        self.reach = float(np.max(np.hypot(*(obj[:, :2] - self.cog).T) + obj[:, 2]))
        self.centroid0 = self.tools0[:, :2].mean(axis=0)
        self.extent0 = self._extent(self.centroid0, self.tools0)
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

    def _tools_now(self) -> tuple[Disks, NDArray[np.float64], NDArray[np.float64], float,
                                  NDArray[np.float64]]:
        """Tool disks and their centres' hull, both to be shifted by the returned shift (the
        rigid formation's displacement, or 0), the bounding circle's centre and radius (world),
        and the tools' mean displacement."""
        if self.rigid:  # the formation moves as one: shift what was computed at the start
            shift = self.world.tool_positions(first=True)[0] - self.start[0]
            return self.tools0, self.hull0, shift, self.extent0, shift
        positions = self.world.tool_positions()
        tools = self.tool_local.copy()
        tools[:, :2] += positions[self.tool_of]
        centroid = tools[:, :2].mean(axis=0)
        hull = np.ascontiguousarray(hull_vertices(tools[:, :2]))
        return (tools, hull, np.zeros(2), self._extent(centroid, tools),
                (positions - self.start).mean(axis=0))

    def _scene(self, t: float, pose: tuple[float, float, float], tools: Disks,
               offset: NDArray[np.float64]) -> Scene:
        x, y, angle = pose
        c, s = math.cos(angle), math.sin(angle)
        obj = self.obj.copy()
        obj[:, 0] = c * self.obj[:, 0] - s * self.obj[:, 1] + x
        obj[:, 1] = s * self.obj[:, 0] + c * self.obj[:, 1] + y
        parts = np.split(tools, np.cumsum([len(d) for d in self.tool_disks])[:-1])
        return Scene(t, obj, parts, offset)

    def observe(self, t: float) -> bool:
        """Check the scene at time ``t`` (s; 0: the start, no escape test); True once every
        test has fired."""
        pose = self.world.object_pose()
        x, y, angle = pose
        tools, hull, shift, extent, offset = self._tools_now()
        tx, ty = float(shift[0]), float(shift[1])
        depth, relative, gap = scene_checks(self.obj, x, y, angle, tools, hull,
                                            self.hull_radius, tx, ty)
        c, s = math.cos(angle), math.sin(angle)
        cx = c * self.cog[0] - s * self.cog[1] + x
        cy = s * self.cog[0] + c * self.cog[1] + y
        if self.snapshots:
            world_tools = tools.copy()
            world_tools[:, :2] += shift
            scene = self._scene(t, pose, world_tools, offset)
            self.path.append(np.array([t, cx - offset[0], cy - offset[1]]))
            if t == 0.0:
                self.scenes["start"] = scene
            if t == 0.0 or depth > self.depth:
                self.scenes["deepest"] = scene
        self.depth, self.relative = max(self.depth, depth), max(self.relative, relative)
        if t == 0.0:
            return False
        for test in self.tests:
            if test in self.fired:
                continue
            if test == "hull":
                escaped = _hull_distance(cx - tx, cy - ty, hull) > 0
            elif test == "literal":
                escaped = gap > 0
            else:
                centroid = self.centroid0 + shift if self.rigid else tools[:, :2].mean(axis=0)
                escaped = math.hypot(cx - centroid[0], cy - centroid[1]) > extent + self.reach
            if escaped:
                self.fired[test] = t
                self.depth_at[test], self.relative_at[test] = self.depth, self.relative
                if self.snapshots:
                    self.scenes[test] = scene
        return len(self.fired) == len(self.tests)

    def record(self, params: ShakeParams, substeps: int) -> TrialRecord:
        return TrialRecord(
            escape_s={k: self.fired.get(k, params.t_max) for k in self.tests},
            penetration={k: self.depth_at.get(k, self.depth) for k in self.tests},
            relative_penetration={k: self.relative_at.get(k, self.relative) for k in self.tests},
            deepest_relative=self.relative,
            sound=self.relative <= params.overlap_tolerance,
            substeps=substeps,
            scenes=self.scenes,
            path=np.array(self.path) if self.snapshots else None,
        )


def shake_trial(
    object_disks: ArrayLike,
    tools: Sequence[ArrayLike],
    params: ShakeParams,
    rng: np.random.Generator,
    tests: Sequence[str] = ESCAPE_TESTS,
    snapshots: bool = False,
) -> TrialRecord:
    """One trial: shake ``tools`` (one ``(n_k, 3)`` disk array each) around the object (disks
    ``(N, 3)`` at its pose) until every escape test in ``tests`` has fired or ``params.t_max``.

    The deepest object-tool overlap is checked after every physics step; ``snapshots`` also
    records the scenes and the object's path (for figures). The physics does not depend on
    ``tests`` or ``snapshots``, so the same ``rng`` state gives the same trajectory and the same
    escape times for any of them.
    """
    obj = np.ascontiguousarray(as_disks(object_disks, "object_disks"))
    tool_disks = [as_disks(t, f"tools[{k}]") for k, t in enumerate(tools)]
    if not tool_disks:
        raise ValueError("tools is empty: at least one caging tool is needed")
    unknown = sorted(set(tests) - set(ESCAPE_TESTS))
    if unknown or not tests:
        raise ValueError(f"tests must be a non-empty subset of {ESCAPE_TESTS}, got {tests!r}")
    substeps = physics_substeps(params, obj, np.concatenate(tool_disks))
    world = make_world(obj, tool_disks, params)
    monitor = _Monitor(obj, tool_disks, world, tests, snapshots,
                       rigid=not params.independent or len(tool_disks) == 1)
    monitor.observe(0.0)
    dt = params.alpha / substeps
    speed = params.step / params.alpha
    for i in range(int(np.ceil(params.t_max / dt - 1e-9))):
        if i % substeps == 0:
            draws = rng.integers(len(RANDOM_STEPS),
                                 size=len(tool_disks) if params.independent else 1)
            world.set_tool_velocities(RANDOM_STEPS[np.resize(draws, len(tool_disks))] * speed)
        world.step(dt)
        if monitor.observe(min((i + 1) * dt, params.t_max)):
            break
    return monitor.record(params, substeps)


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
    return shake_trial(object_disks, tools, params, rng, tests=(test,)).escape_s[test]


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
