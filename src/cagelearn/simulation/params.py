"""Parameters of the random-shaking simulation and the bounds that keep it sound.

A physics step moves every tool by at most ``travel = step * sqrt(2) / substeps`` workspace
units (the walk's longest step is the diagonal ``(1, 1)``). Each engine has a bound on that
travel below which it cannot let an object disk pass into a tool disk
(:func:`physics_substeps`): Box2D's continuous collision and its per-step translation limit
(``BOX2D_MAX_TRAVEL``), pymunk (no swept collision) a fraction of the smallest disk radius
(``PYMUNK_TRAVEL_PER_RADIUS``). ``substeps=None`` takes the least number of physics steps per
stride within the bound; an explicit ``substeps`` above it is refused with the bound named.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from cagelearn.geometry import Disks

RANDOM_STEPS: NDArray[np.float64] = np.array(
    [(1, 0), (0, 1), (1, 1), (-1, 0), (0, -1), (-1, -1)], dtype=np.float64
)
"""The random walk's steps (paper Sec. 8.3.1), drawn with equal probability."""

ESCAPE_TESTS: tuple[str, ...] = ("hull", "literal", "separated")
"""The escape tests (``cagelearn.simulation.trial``): centre of mass outside the hull of the tool
disk centres; every object disk outside the hull of the tool disks (the paper's wording); the
object clear of the tools' bounding circle (the rrt labeller's escape region)."""

ENGINES: tuple[str, ...] = ("box2d", "pymunk")
"""Physics engines (``cagelearn.simulation.engines``); ``box2d`` is the default (docs/physics.md
compares them)."""

BOX2D_SCALE: float = 4.0
"""Box2D metres per workspace unit: its fixed contact slop (5 mm) becomes 1.25e-3 units."""
BOX2D_MAX_TRAVEL: float = 0.75 * 2.0 / BOX2D_SCALE
"""Most a tool may move in one physics step under Box2D, workspace units: 3/4 of Box2D's
per-step translation limit (2 m), so that no body is clamped."""
PYMUNK_TRAVEL_PER_RADIUS: float = 0.25
"""Most a tool may move in one physics step under pymunk, as a fraction of the smallest disk
radius of the scene (pymunk has no swept collision: a step longer than a radius tunnels)."""

DEFAULT_OVERLAP_TOLERANCE: float = 0.05
"""A trial's deepest object-tool overlap, relative to the smaller radius of the pair, above which
the trial is flagged as unsound."""


@dataclass(frozen=True)
class ShakeParams:
    """Parameters of the random-shaking simulation.

    Attributes:
        alpha: stride: seconds between random steps (the paper's 0.05 s).
        step: length of a unit step ``(1, 0)``, workspace units.
        t_max: cut-off, seconds; a trial that has not escaped by then reports ``t_max``.
        substeps: physics steps per stride (escape is checked after each); None: the least
            within the engine's travel bound (:func:`physics_substeps`).
        damping: fraction of the object's velocity kept after one second of free motion.
        friction: each body's Coulomb friction coefficient; a contact's is the product of the
            two (0.6: 0.36).
        density: object mass per unit area.
        independent: every tool draws its own step (default: one step for all tools).
        escape_test: when the object has escaped, one of :data:`ESCAPE_TESTS`.
        engine: one of :data:`ENGINES`.
        overlap_tolerance: deepest overlap (relative to the smaller radius) a sound trial may
            reach; deeper trials are flagged.
    """

    alpha: float = 0.05
    step: float = 1.0
    t_max: float = 5.0
    substeps: int | None = None
    damping: float = 0.2
    friction: float = 0.6
    density: float = 1.0
    independent: bool = False
    escape_test: str = "hull"
    engine: str = "box2d"
    overlap_tolerance: float = DEFAULT_OVERLAP_TOLERANCE

    def __post_init__(self) -> None:
        if self.escape_test not in ESCAPE_TESTS:
            raise ValueError(f"ShakeParams.escape_test must be one of {ESCAPE_TESTS}, "
                             f"got {self.escape_test!r}")
        if self.engine not in ENGINES:
            raise ValueError(f"ShakeParams.engine must be one of {ENGINES}, got {self.engine!r}")
        for name in ("alpha", "step", "t_max", "density", "overlap_tolerance"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"ShakeParams.{name} must be a finite number > 0, got {value!r}")
        if self.substeps is not None and (not isinstance(self.substeps, int)
                                          or isinstance(self.substeps, bool)
                                          or self.substeps < 1):
            raise ValueError(f"ShakeParams.substeps must be a positive int or None, "
                             f"got {self.substeps!r}")
        if not 0 <= self.damping <= 1:
            raise ValueError(f"ShakeParams.damping must lie in [0, 1], got {self.damping!r}")
        if not self.friction >= 0:
            raise ValueError(f"ShakeParams.friction must be >= 0, got {self.friction!r}")
        if self.engine == "box2d" and self.substeps is not None:
            travel_bound(self, None)  # refuse an unstable explicit substeps at once

    @property
    def stride_travel(self) -> float:
        """The longest tool move in one stride, workspace units (the diagonal step)."""
        return self.step * math.sqrt(2.0)


def travel_bound(params: ShakeParams, smallest_radius: float | None) -> float:
    """The most a tool may move in one physics step under ``params.engine`` (units);
    ``smallest_radius``: the smallest disk radius of the scene (pymunk's bound needs it).
    Raises ValueError, naming the bound, if an explicit ``params.substeps`` exceeds it."""
    if params.engine == "box2d":
        bound, why = BOX2D_MAX_TRAVEL, f"Box2D's limit {BOX2D_MAX_TRAVEL:g} units"
    else:
        if smallest_radius is None:
            return math.inf
        bound = PYMUNK_TRAVEL_PER_RADIUS * smallest_radius
        why = (f"pymunk's limit {PYMUNK_TRAVEL_PER_RADIUS:g} x the smallest disk radius "
               f"{smallest_radius:.4g} = {bound:.4g} units")
    if params.substeps is not None:
        travel = params.stride_travel / params.substeps
        if travel > bound:
            least = math.ceil(params.stride_travel / bound)
            raise ValueError(
                f"ShakeParams(step={params.step:g}, substeps={params.substeps}) moves a tool "
                f"{travel:.4g} units per physics step, above {why}: use substeps >= {least} "
                f"(or substeps=None), or a shorter step")
    return bound


def physics_substeps(params: ShakeParams, object_disks: Disks, tool_disks: Disks) -> int:
    """Physics steps per stride for this scene: ``params.substeps`` if given (checked against
    the engine's bound), else the least that keeps every tool within the bound."""
    smallest = float(min(object_disks[:, 2].min(), tool_disks[:, 2].min()))
    bound = travel_bound(params, smallest)
    if params.substeps is not None:
        return params.substeps
    return max(1, math.ceil(params.stride_travel / bound - 1e-12))
