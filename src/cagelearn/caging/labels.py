"""The label of one configuration: clearance measure Q_cl and C_cage membership."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class CageLabel:
    """Label of one configuration (object at its given pose, tools fixed).

    All lengths are in the scene's units (workspace units for dataset scenes).

    Attributes:
        q_cl: clearance measure Q_cl, the largest tool offset at which the object can still
            escape (bottleneck clearance of the best escaping path); 0 for a complete cage.
        eps_col: signed object-tool clearance at the configuration (the offset that collides).
        in_cage: ``eps_col - q_cl > tolerance`` and no collision: the configuration is in C_cage.
        collision: ``eps_col <= 0``.
        complete_cage: no escaping path exists even at offset 0.
        method: the labeller that produced the label (``"grid"`` or ``"rrt"``).
        tolerance: the labeller's error bound on ``q_cl`` (same units), used for ``in_cage``.
    """

    q_cl: float
    eps_col: float
    in_cage: bool
    collision: bool
    complete_cage: bool
    method: str
    tolerance: float


def decide_in_cage(q_cl: float, eps_col: float, tolerance: float) -> bool:
    """C_cage membership: ``eps_col > 0`` and ``eps_col - q_cl > tolerance``."""
    return bool(eps_col > 0 and eps_col - q_cl > tolerance)


def collision_label(eps_col: float, method: str, tolerance: float) -> CageLabel:
    """The label of a configuration in collision (``eps_col <= 0``): Q_cl = 0, not in C_cage."""
    return CageLabel(
        q_cl=0.0,
        eps_col=float(eps_col),
        in_cage=False,
        collision=True,
        complete_cage=False,
        method=method,
        tolerance=float(tolerance),
    )
