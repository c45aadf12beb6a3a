"""Physics engines for the shaking simulation, behind one small interface.

The object is one dynamic body made of its disks (no gravity: a top view), each caging tool a
kinematic body of its disks at the mean of its disk centres, moved by setting its velocity.
Both engines get the same parameters: linear and angular damping (``params.damping`` kept per
second), a contact friction of ``params.friction ** 2``, no restitution.

* :class:`Box2DWorld` (default): Box2D 2.3 (``box2d`` on PyPI). Its continuous collision
  (time of impact) keeps the dynamic object from tunnelling into the moving kinematic tools;
  the world is scaled by :data:`~cagelearn.simulation.params.BOX2D_SCALE` metres per unit so
  that Box2D's fixed 5 mm contact slop is 1.25e-3 units.
* :class:`PymunkWorld`: pymunk 7 (Chipmunk 2D), with a small collision slop and more solver
  iterations; it has no swept collision, so its substeps must keep the tools' travel per
  physics step below a fraction of the smallest radius (``params.physics_substeps``).

Both are deterministic: the same operations give the same trajectory.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from cagelearn.geometry import Disks
from cagelearn.simulation.params import BOX2D_SCALE, ShakeParams

BOX2D_ITERATIONS: tuple[int, int] = (10, 10)
"""Box2D's velocity and position iterations per step."""
PYMUNK_ITERATIONS: int = 30
PYMUNK_COLLISION_SLOP: float = 1e-3
"""Overlap pymunk leaves uncorrected, units (its default, 0.1, is half a small disk)."""


class PhysicsWorld(Protocol):
    """One simulated scene: the object among its tools."""

    def set_tool_velocities(self, velocities: NDArray[np.float64]) -> None:
        """Set every tool's velocity, ``(K, 2)`` units per second."""

    def step(self, dt: float) -> None:
        """Advance by ``dt`` seconds."""

    def object_pose(self) -> tuple[float, float, float]:
        """The object's pose ``(x, y, angle)``: a disk at ``p`` at the start is now at
        ``R(angle) p + (x, y)`` (units, radians)."""

    def tool_positions(self, first: bool = False) -> NDArray[np.float64]:
        """``(K, 2)``: each tool's reference point (its mean disk centre at the start), units;
        ``first``: only the first tool's, ``(1, 2)`` (a rigid formation moves as it does)."""


def _damping_rate(kept_per_second: float) -> float:
    """The damping coefficient ``c`` (1/s) of ``v' = -c v`` that keeps ``kept_per_second``."""
    return 1e6 if kept_per_second <= 0 else -math.log(kept_per_second)


class Box2DWorld:
    """The scene in Box2D (module docstring)."""

    def __init__(self, object_disks: Disks, tools: list[Disks], params: ShakeParams) -> None:
        import Box2D  # the engine is imported only where a trial runs

        k = BOX2D_SCALE
        friction = params.friction ** 2  # Box2D mixes sqrt(f_a f_b): f for equal coefficients
        damping = _damping_rate(params.damping)
        self._world = Box2D.b2World(gravity=(0.0, 0.0), doSleep=False)
        self._body = self._world.CreateDynamicBody(
            position=(0.0, 0.0), linearDamping=damping, angularDamping=damping)
        for x, y, r in object_disks:
            self._body.CreateCircleFixture(pos=(float(k * x), float(k * y)), radius=float(k * r),
                                           density=params.density, friction=friction,
                                           restitution=0.0)
        self._tools = []
        for disks in tools:
            ref = disks[:, :2].mean(axis=0)
            body = self._world.CreateKinematicBody(position=(float(k * ref[0]),
                                                             float(k * ref[1])))
            for x, y, r in disks:
                body.CreateCircleFixture(pos=(float(k * (x - ref[0])), float(k * (y - ref[1]))),
                                         radius=float(k * r), friction=friction, restitution=0.0)
            self._tools.append(body)

    def set_tool_velocities(self, velocities: NDArray[np.float64]) -> None:
        for body, (vx, vy) in zip(self._tools, velocities * BOX2D_SCALE, strict=True):
            body.linearVelocity = (float(vx), float(vy))

    def step(self, dt: float) -> None:
        self._world.Step(dt, *BOX2D_ITERATIONS)

    def object_pose(self) -> tuple[float, float, float]:
        x, y = self._body.position
        return x / BOX2D_SCALE, y / BOX2D_SCALE, self._body.angle

    def tool_positions(self, first: bool = False) -> NDArray[np.float64]:
        bodies = self._tools[:1] if first else self._tools
        return np.array([tuple(b.position) for b in bodies]) / BOX2D_SCALE


class PymunkWorld:
    """The scene in pymunk (module docstring)."""

    def __init__(self, object_disks: Disks, tools: list[Disks], params: ShakeParams) -> None:
        import pymunk

        from cagelearn.simulation.contacts import object_centre

        self._space = pymunk.Space()
        self._space.gravity = (0.0, 0.0)
        self._space.damping = params.damping
        self._space.iterations = PYMUNK_ITERATIONS
        self._space.collision_slop = PYMUNK_COLLISION_SLOP
        masses = params.density * np.pi * object_disks[:, 2] ** 2
        centre = object_centre(object_disks)
        moment = sum(pymunk.moment_for_circle(float(m), 0.0, float(r),
                                              (float(x - centre[0]), float(y - centre[1])))
                     for m, (x, y, r) in zip(masses, object_disks, strict=True))
        self._body = pymunk.Body(float(masses.sum()), float(moment))
        self._body.center_of_gravity = (float(centre[0]), float(centre[1]))
        shapes = [pymunk.Circle(self._body, float(r), (float(x), float(y)))
                  for x, y, r in object_disks]
        self._space.add(self._body, *shapes)
        self._tools = []
        for disks in tools:
            ref = disks[:, :2].mean(axis=0)
            body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
            body.position = (float(ref[0]), float(ref[1]))
            tool_shapes = [pymunk.Circle(body, float(r), (float(x - ref[0]), float(y - ref[1])))
                           for x, y, r in disks]
            self._space.add(body, *tool_shapes)
            shapes += tool_shapes
            self._tools.append(body)
        for shape in shapes:
            shape.friction, shape.elasticity = params.friction, 0.0

    def set_tool_velocities(self, velocities: NDArray[np.float64]) -> None:
        for body, (vx, vy) in zip(self._tools, velocities, strict=True):
            body.velocity = (float(vx), float(vy))

    def step(self, dt: float) -> None:
        self._space.step(dt)

    def object_pose(self) -> tuple[float, float, float]:
        x, y = self._body.position
        return x, y, self._body.angle

    def tool_positions(self, first: bool = False) -> NDArray[np.float64]:
        bodies = self._tools[:1] if first else self._tools
        return np.array([tuple(b.position) for b in bodies])


def make_world(object_disks: Disks, tools: list[Disks], params: ShakeParams) -> PhysicsWorld:
    """The scene in ``params.engine``."""
    world = {"box2d": Box2DWorld, "pymunk": PymunkWorld}[params.engine]
    return world(object_disks, tools, params)
