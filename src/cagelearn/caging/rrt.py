"""The paper's Alg. 1 (gate-based clearance estimation): bisection over RRT escape queries.

The object (disk union ``(N, 3)``) moves in SE(2) among fixed tools (``(M, 3)``); its given pose
is the identity. ``CanEscape(eps)`` asks OMPL's RRT for a path from the identity to the escape
region along which the object's clearance to the tools stays above ``eps`` (tools inflated by
``eps``), within ``max_iterations`` RRT iterations. Alg. 1 bisects ``eps`` over
``[0, eps_col]`` until the bracket is at most ``tol`` wide and returns its lower end as Q_cl.

Geometry used by the planner (all lengths in the scene's units):

* ``reach = max_i(|p_i| + r_i)``: the object's bounding radius about its reference point (the
  frame origin); ``arm = max_i |p_i|``: how far a disk centre moves per radian of rotation.
* Escape region at offset ``eps``: reference point outside the ball about the tool-disk centroid
  ``c`` of radius ``R + eps`` with ``R = max_j(|q_j - c| + rho_j) + reach``; every configuration
  in collision with the inflated tools lies inside it.
* Translation bounds: the square about ``c`` of half side ``R + eps_col + margin_factor * reach``.
* SE(2) metric: translation distance plus ``arm`` times the shortest-arc angle, a bound on the
  largest disk-centre displacement; the RRT range is ``range_factor * reach`` in that metric.
* Straight exit (default on): a tree state also counts as escaped when the radial translation
  from it (away from ``c``) out of the ball is certified free; that segment completes the path.

Motion checks are certified, not sampled: clearance is 1-Lipschitz in the disk-centre
displacement, so a segment whose interpolated poses, ``h`` apart, have margins
``m_k = clearance - eps > 0`` with ``m_k + m_{k+1} > h`` is collision-free everywhere. Intervals
without that certificate are halved (all at once, vectorised) down to ``resolution``; below it a
segment whose sampled poses are all free is accepted, so the offset is honoured up to
``resolution / 2``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from cagelearn.caging.labels import CageLabel, collision_label, decide_in_cage
from cagelearn.geometry import Disks, as_disks, clearance

METHOD = "rrt"

DEFAULT_TOL: float = 0.05
"""Default bisection tolerance on Q_cl, in scene units (0.05 px at the 64x64 input)."""

DEFAULT_MAX_ITERATIONS: int = 10_000
"""Default RRT iteration cap per escape query (the paper used 4,000,000)."""

DEFAULT_RANGE_FACTOR: float = 0.05
"""Default RRT range (largest extension) in units of the object's bounding radius."""

DEFAULT_MARGIN_FACTOR: float = 1.0
"""Default margin of the translation box beyond the escape ball, in object bounding radii."""

_OMPL_SEED_HIGH: int = 2**31 - 1
"""OMPL seeds are drawn in ``[1, 2^31 - 1]`` (OMPL ignores a seed of 0)."""

__all__ = [
    "DEFAULT_MARGIN_FACTOR",
    "DEFAULT_MAX_ITERATIONS",
    "DEFAULT_RANGE_FACTOR",
    "DEFAULT_TOL",
    "CertifiedSegment",
    "EscapeQuery",
    "EscapeResult",
    "PoseClearance",
    "label_rrt",
    "label_rrt_batch",
]


class PoseClearance:
    """Vectorised clearance of one object at many SE(2) poses to fixed tools.

    ``object_disks``: ``(N, 3)`` at the identity pose; ``tool_disks``: ``(M, 3)``.
    """

    def __init__(self, object_disks: Disks, tool_disks: Disks) -> None:
        self.object_xy = object_disks[:, :2]
        self.tool_xy = tool_disks[:, :2]
        self.tool_r = tool_disks[:, 2]
        self.pair_radii = object_disks[:, 2, None] + tool_disks[None, :, 2]  # (N, M)
        centre_norm = np.hypot(object_disks[:, 0], object_disks[:, 1])
        self.reach = float(np.max(centre_norm + object_disks[:, 2]))
        self.arm = float(np.max(centre_norm))

    def exact(self, poses: NDArray[np.float64], tools: NDArray[np.bool_] | None = None) -> NDArray:
        """Signed clearance at ``poses`` ``(K, 3)`` (x, y, theta), shape ``(K,)``.

        ``tools`` (``(M,)`` bool) restricts the minimum to those tool disks.
        """
        tool_xy = self.tool_xy if tools is None else self.tool_xy[tools]
        pair_radii = self.pair_radii if tools is None else self.pair_radii[:, tools]
        c, s = np.cos(poses[:, 2:3]), np.sin(poses[:, 2:3])
        px, py = self.object_xy[:, 0], self.object_xy[:, 1]
        x = c * px - s * py + poses[:, 0:1]  # (K, N)
        y = s * px + c * py + poses[:, 1:2]
        dx = x[:, :, None] - tool_xy[:, 0]  # (K, N, M), updated in place: sqrt(dx² + dy²) - r
        dy = y[:, :, None] - tool_xy[:, 1]
        dx *= dx
        dy *= dy
        dx += dy
        np.sqrt(dx, out=dx)
        dx -= pair_radii
        return dx.reshape(len(poses), -1).min(axis=1)

    def capped_margin(self, poses: NDArray[np.float64], eps: float, cap: float) -> NDArray:
        """``min(clearance - eps, cap)`` at ``poses`` ``(K, 3)``, shape ``(K,)`` (``cap > 0``).

        Bounding-circle test first: ``|t - q_j| - rho_j - reach`` bounds the clearance to tool
        disk ``j`` from below, so poses (and tool disks) whose bound reaches ``cap`` skip the
        pair check.
        """
        gap = np.hypot(poses[:, 0:1] - self.tool_xy[:, 0], poses[:, 1:2] - self.tool_xy[:, 1]) - (
            self.tool_r + self.reach + eps
        )  # (K, M)
        close = gap < cap
        near = close.any(axis=1)
        margin = np.full(len(poses), cap)
        if near.any():
            tools = close[near].any(axis=0)
            margin[near] = np.minimum(self.exact(poses[near], tools) - eps, cap)
        return margin


def _interpolate(start: NDArray, delta: NDArray, s: NDArray) -> NDArray:
    """Poses ``start + s * delta`` for fractions ``s`` ``(K,)``, shape ``(K, 3)``."""
    return start + s[:, None] * delta


class CertifiedSegment:
    """Collision check of a straight SE(2) segment at offset ``eps`` (see module docstring).

    ``step``: initial spacing of the interpolated poses (largest disk-centre displacement);
    ``resolution``: finest spacing, below which sampled-free intervals are accepted.
    """

    def __init__(self, geometry: PoseClearance, step: float, resolution: float) -> None:
        self.geometry = geometry
        self.step = step
        self.resolution = resolution
        self.eps = 0.0

    def displacement(self, delta: NDArray) -> float:
        """Bound on the largest disk-centre displacement along ``delta`` = (dx, dy, dtheta)."""
        return math.hypot(delta[0], delta[1]) + self.geometry.arm * abs(delta[2])

    def is_free(self, start: NDArray, delta: NDArray) -> bool:
        """Whether the segment ``start + s * delta``, ``s`` in [0, 1], keeps clearance > eps."""
        length = self.displacement(delta)
        n = max(1, math.ceil(length / self.step))
        h = length / n
        s = np.arange(n + 1) / n
        margin = self.geometry.capped_margin(_interpolate(start, delta, s), self.eps, max(h, 1e-12))
        if (margin <= 0).any():
            return False
        left_s, left_m = s[:-1], margin[:-1]
        right_s, right_m = s[1:], margin[1:]
        open_ = left_m + right_m <= h
        while open_.any():
            if h <= self.resolution:  # free samples h apart: clearance > eps - h / 2 between
                return True
            left_s, left_m = left_s[open_], left_m[open_]
            right_s, right_m = right_s[open_], right_m[open_]
            mid_s = (left_s + right_s) / 2
            h /= 2
            mid_m = self.geometry.capped_margin(_interpolate(start, delta, mid_s), self.eps, h)
            if (mid_m <= 0).any():
                return False
            left_s = np.concatenate([left_s, mid_s])
            left_m = np.concatenate([left_m, mid_m])
            right_s = np.concatenate([mid_s, right_s])
            right_m = np.concatenate([mid_m, right_m])
            open_ = left_m + right_m <= h
        return True


def _state_pose(state: ob.State) -> NDArray[np.float64]:
    return np.array([state.getX(), state.getY(), state.getYaw()])


def _shortest_arc(start: NDArray, end: NDArray) -> NDArray:
    """``end - start`` with the angle wrapped to ``[-pi, pi)``."""
    delta = end - start
    delta[2] = (delta[2] + math.pi) % (2 * math.pi) - math.pi
    return delta


class _SegmentMotionValidator(ob.MotionValidator):
    """OMPL motion validator delegating to a :class:`CertifiedSegment`."""

    def __init__(self, si: ob.SpaceInformation, segment: CertifiedSegment) -> None:
        super().__init__(si)
        self.segment = segment
        self.motions = 0

    def checkMotion(self, s1: ob.State, s2: ob.State) -> bool:  # OMPL's name
        self.motions += 1
        start = _state_pose(s1)
        return self.segment.is_free(start, _shortest_arc(start, _state_pose(s2)))


class _EscapeGoal(ob.GoalRegion):
    """OMPL goal region: states from which ``distance(pose)`` (>= 0) is 0 have escaped."""

    def __init__(self, si: ob.SpaceInformation, distance: Callable[[NDArray], float]) -> None:
        super().__init__(si)
        self.distance = distance
        self.setThreshold(1e-9)  # isSatisfied is distanceGoal < threshold: must be positive

    def distanceGoal(self, state: ob.State) -> float:  # OMPL's name
        return self.distance(_state_pose(state))


@dataclass(frozen=True)
class EscapeResult:
    """Outcome of one escape query: ``escaped``, RRT ``iterations`` and ``motions`` checked."""

    escaped: bool
    iterations: int
    motions: int


class EscapeQuery:
    """``CanEscape(eps)`` of Alg. 1 for one configuration (object at the identity pose).

    Args:
        object_disks: ``(N, 3)`` object disks at the identity pose.
        tool_disks: ``(M, 3)`` tool disks.
        max_iterations: RRT iteration cap per query.
        range_factor: RRT range (largest extension) = ``range_factor * reach``.
        margin_factor: the translation box exceeds the escape ball by ``margin_factor * reach``.
        motion_step: initial interpolation spacing of motion checks (scene units).
        resolution: finest interpolation spacing (scene units).
        straight_exit: also count a state as escaped when the straight translation from it,
            away from the tools' centre, to the escape region is certified free.
    """

    def __init__(
        self,
        object_disks: Disks,
        tool_disks: Disks,
        *,
        max_iterations: int,
        range_factor: float,
        margin_factor: float,
        motion_step: float,
        resolution: float,
        straight_exit: bool,
    ) -> None:
        self.geometry = PoseClearance(object_disks, tool_disks)
        self.segment = CertifiedSegment(self.geometry, motion_step, resolution)
        self.max_iterations = max_iterations
        self.straight_exit = straight_exit
        self.eps_col = clearance(object_disks, tool_disks)
        self.centre = np.mean(tool_disks[:, :2], axis=0)
        tool_extent = float(
            np.max(np.hypot(*(tool_disks[:, :2] - self.centre).T) + tool_disks[:, 2])
        )
        self.ball_radius = tool_extent + self.geometry.reach
        reach = self.geometry.reach
        self.half_side = self.ball_radius + max(self.eps_col, 0.0) + margin_factor * reach
        self.range = range_factor * reach
        # SE(2) distance = |dt| + weight * |dtheta|: the disk-centre displacement bound (a
        # single centred disk has arm 0; a small weight keeps the metric non-degenerate)
        self.angle_weight = max(self.geometry.arm, 1e-3 * reach)

    def can_escape(self, eps: float, ompl_seed: int) -> EscapeResult:
        """Whether RRT finds a path with clearance > ``eps`` to the escape region."""
        ou.setLogLevel(ou.LOG_NONE)
        ou.RNG.setSeed(ompl_seed)
        space = ob.SE2StateSpace()
        bounds = ob.RealVectorBounds(2)
        bounds.setLow(0, self.centre[0] - self.half_side)
        bounds.setHigh(0, self.centre[0] + self.half_side)
        bounds.setLow(1, self.centre[1] - self.half_side)
        bounds.setHigh(1, self.centre[1] + self.half_side)
        space.setBounds(bounds)
        space.setSubspaceWeight(1, self.angle_weight)
        si = ob.SpaceInformation(space)
        self.segment.eps = eps
        si.setStateValidityChecker(self._state_checker(eps))
        validator = _SegmentMotionValidator(si, self.segment)
        si.setMotionValidator(validator)
        si.setup()
        start = space.allocState()
        start.setX(0.0)
        start.setY(0.0)
        start.setYaw(0.0)
        pdef = ob.ProblemDefinition(si)
        pdef.addStartState(start)
        pdef.setGoal(_EscapeGoal(si, self.escape_distance))
        planner = og.RRT(si)
        planner.setRange(self.range)
        planner.setProblemDefinition(pdef)
        planner.setup()
        counter = _IterationCap(self.max_iterations)
        planner.solve(ob.PlannerTerminationCondition(counter))
        return EscapeResult(pdef.hasExactSolution(), counter.count, validator.motions)

    def escape_distance(self, pose: NDArray[np.float64]) -> float:
        """How far ``pose``'s reference point is from the escape region at the current offset.

        0 outside the ball of radius ``R + eps``; with ``straight_exit`` also 0 where the
        radial translation from ``pose`` out to that ball is certified free (that segment
        completes an escaping path).
        """
        offset = pose[:2] - self.centre
        d = math.hypot(offset[0], offset[1])
        gap = self.ball_radius + self.segment.eps - d
        if gap <= 0:
            return 0.0
        if self.straight_exit:
            direction = offset / d if d > 0 else np.array([1.0, 0.0])
            if self.segment.is_free(pose, np.array([*(gap * direction), 0.0])):
                return 0.0
        return gap

    def _state_checker(self, eps: float) -> Callable[[ob.State], bool]:
        def is_valid(state: ob.State) -> bool:
            pose = _state_pose(state)[None, :]
            return bool(self.geometry.capped_margin(pose, eps, 1.0)[0] > 0)

        return is_valid


class _IterationCap:
    """Planner termination condition: true once called more than ``cap`` times."""

    def __init__(self, cap: int) -> None:
        self.cap = cap
        self.count = 0

    def __call__(self) -> bool:
        if self.count >= self.cap:
            return True
        self.count += 1
        return False


def _check_positive(name: str, value: float | None, allow_none: bool = False) -> None:
    if value is None and allow_none:
        return
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float, np.integer, np.floating))
        or not (np.isfinite(value) and value > 0)
    ):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")


def _check_options(
    tol: float,
    max_iterations: int,
    range_factor: float,
    margin_factor: float,
    motion_step: float | None,
    resolution: float | None,
    straight_exit: bool,
) -> None:
    _check_positive("tol", tol)
    _check_positive("range_factor", range_factor)
    _check_positive("margin_factor", margin_factor)
    _check_positive("motion_step", motion_step, allow_none=True)
    _check_positive("resolution", resolution, allow_none=True)
    if not isinstance(straight_exit, (bool, np.bool_)):
        raise ValueError(f"straight_exit must be a bool, got {straight_exit!r}")
    if (
        isinstance(max_iterations, bool)
        or not isinstance(max_iterations, (int, np.integer))
        or max_iterations < 1
    ):
        raise ValueError(f"max_iterations must be an integer >= 1, got {max_iterations!r}")


def _check_seed(seed: int | Sequence[int]) -> None:
    entries = [seed] if np.ndim(seed) == 0 else list(seed)  # type: ignore[arg-type]
    for entry in entries:
        if isinstance(entry, bool) or not isinstance(entry, (int, np.integer)) or entry < 0:
            raise ValueError(f"seed must be an integer >= 0 (or a sequence of them), got {seed!r}")


def label_rrt(
    object_disks: Disks,
    tool_disks: Disks,
    *,
    tol: float = DEFAULT_TOL,
    max_iterations: int = DEFAULT_MAX_ITERATIONS,
    seed: int | Sequence[int] = 0,
    range_factor: float = DEFAULT_RANGE_FACTOR,
    margin_factor: float = DEFAULT_MARGIN_FACTOR,
    motion_step: float | None = None,
    resolution: float | None = None,
    straight_exit: bool = True,
) -> CageLabel:
    """Label one configuration with Alg. 1; options as in :func:`label_rrt_batch`.

    ``seed`` is an integer or a sequence of integers (it seeds ``numpy.random.default_rng``,
    which draws one OMPL seed per escape query).
    """
    _check_options(
        tol, max_iterations, range_factor, margin_factor, motion_step, resolution, straight_exit
    )
    _check_seed(seed)
    obj = as_disks(object_disks, "object_disks")
    tools = as_disks(tool_disks, "tool_disks")
    eps_col = clearance(obj, tools)
    if eps_col <= 0:
        return collision_label(eps_col, METHOD, tol)
    ou.setLogLevel(ou.LOG_NONE)
    query = EscapeQuery(
        obj,
        tools,
        max_iterations=max_iterations,
        range_factor=range_factor,
        margin_factor=margin_factor,
        motion_step=0.5 * float(np.min(tools[:, 2])) if motion_step is None else motion_step,
        resolution=tol / 2 if resolution is None else resolution,
        straight_exit=straight_exit,
    )
    seeds = np.random.default_rng(seed)

    def can_escape(eps: float) -> bool:
        return query.can_escape(eps, int(seeds.integers(1, _OMPL_SEED_HIGH))).escaped

    if not can_escape(0.0):
        return CageLabel(0.0, eps_col, decide_in_cage(0.0, eps_col, tol), False, True, METHOD, tol)
    eps_min, eps_max = 0.0, eps_col  # at eps >= eps_col the start itself collides
    while eps_max - eps_min > tol:
        eps = (eps_min + eps_max) / 2
        if can_escape(eps):
            eps_min = eps
        else:
            eps_max = eps
    in_cage = decide_in_cage(eps_min, eps_col, tol)
    return CageLabel(eps_min, eps_col, in_cage, False, False, METHOD, tol)


def label_rrt_batch(
    object_disks: Disks,
    tool_disks: Sequence[Disks],
    *,
    tol: float = DEFAULT_TOL,
    max_iterations: int = DEFAULT_MAX_ITERATIONS,
    seed: int = 0,
    range_factor: float = DEFAULT_RANGE_FACTOR,
    margin_factor: float = DEFAULT_MARGIN_FACTOR,
    motion_step: float | None = None,
    resolution: float | None = None,
    straight_exit: bool = True,
) -> list[CageLabel]:
    """Label configurations of one object with Alg. 1 (bisection over OMPL RRT escape queries).

    Args:
        object_disks: ``(N, 3)`` object disks at the configuration pose.
        tool_disks: one ``(M_k, 3)`` tool-disk array per configuration.
        tol: bisection stops when the bracket on Q_cl is at most ``tol`` wide (scene units);
            recorded as the label's tolerance and used for ``in_cage``.
        max_iterations: RRT iteration cap per escape query; a query that hits it counts as
            caged, so Q_cl is underestimated when the cap is too small.
        seed: configuration ``k`` draws its OMPL seeds from ``default_rng([seed, k])``; the
            same seed and inputs give identical labels.
        range_factor: RRT range (largest extension) = ``range_factor * reach``, ``reach`` the
            object's bounding radius about its reference point.
        margin_factor: margin of the translation box beyond the escape ball, times ``reach``.
        motion_step: initial spacing of motion-check poses (largest disk-centre displacement);
            default half the smallest tool radius.
        resolution: finest motion-check spacing; default ``tol / 2``.
        straight_exit: a tree state also counts as escaped when the radial translation from
            it to the escape region is certified free (the path is then tree + that segment);
            ``False`` runs the RRT all the way to the escape region.

    Returns:
        One :class:`CageLabel` per configuration, ``method="rrt"``, ``tolerance=tol``.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    return [
        label_rrt(
            object_disks,
            tools,
            tol=tol,
            max_iterations=max_iterations,
            seed=[int(seed), k],
            range_factor=range_factor,
            margin_factor=margin_factor,
            motion_step=motion_step,
            resolution=resolution,
            straight_exit=straight_exit,
        )
        for k, tools in enumerate(tool_disks)
    ]
