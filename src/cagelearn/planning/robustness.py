"""How a verified cage holds when the object is not quite where it was seen.

The object's pose is perturbed by seeded draws, uniform in ``±max_shift`` units per axis and
``±max_turn`` radians about the object's centre ``c``; moving the object by ``(R, t)`` about
``c`` with the tools fixed is the same configuration as moving the tools by its inverse with the
object fixed, so one labeller serves every pose.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from cagelearn.caging.labels import CageLabel
from cagelearn.geometry import Disks, rotation_matrix
from cagelearn.planning.formations import object_centre
from cagelearn.planning.labelling import ThreadedLabeller
from cagelearn.planning.result import Robustness

DEFAULT_POSES: int = 8
DEFAULT_SHIFT: float = 1.0
"""Units per axis (one pixel of the 64x64 network input)."""
DEFAULT_TURN_DEG: float = 5.0


def object_poses(n_poses: int, max_shift: float, max_turn: float, rng: np.random.Generator
                 ) -> NDArray[np.float64]:
    """``(n_poses, 3)`` object poses ``dx, dy, dtheta`` (units, radians), uniform in the box
    ``±max_shift``, ``±max_turn``."""
    return np.column_stack([
        rng.uniform(-max_shift, max_shift, size=(n_poses, 2)),
        rng.uniform(-max_turn, max_turn, size=n_poses),
    ])


def planner_poses(seed: int, n_poses: int = DEFAULT_POSES, max_shift: float = DEFAULT_SHIFT,
                  max_turn: float = np.radians(DEFAULT_TURN_DEG)) -> NDArray[np.float64]:
    """The perturbed poses ``(n_poses, 3)`` a plan of seed ``seed`` measures its cages under
    (:func:`object_poses` drawn from the planner's stream ``[seed, 2]``)."""
    return object_poses(n_poses, max_shift, max_turn, np.random.default_rng([seed, 2]))


def tools_seen_from(tool_disks: Disks, pose: NDArray[np.float64],
                    centre: NDArray[np.float64] | None = None) -> Disks:
    """The tools ``(M, 3)`` in the frame of the object turned by ``pose[2]`` about ``centre``
    (default the origin) and shifted by ``pose[:2]``: ``c + R^T (q - c - t)``."""
    c = np.zeros(2) if centre is None else np.asarray(centre, dtype=np.float64)
    out = np.array(tool_disks, dtype=np.float64, copy=True)
    out[:, :2] = (out[:, :2] - c - pose[:2]) @ rotation_matrix(float(pose[2])) + c
    return out


def robustness(labeller: ThreadedLabeller, tool_disks: Disks, poses: NDArray[np.float64],
               max_shift: float, max_turn: float, centre: NDArray[np.float64] | None = None
               ) -> Robustness:
    """Re-label the cage ``tool_disks`` with the object at each of ``poses`` (``(P, 3)``, about
    ``centre``); ``max_shift`` (units) and ``max_turn`` (radians) are recorded."""
    return robustness_of_many(labeller, [tool_disks], poses, max_shift, max_turn, centre)[0]


def robustness_of_many(labeller: ThreadedLabeller, tool_sets: Sequence[Disks],
                       poses: NDArray[np.float64], max_shift: float, max_turn: float,
                       centre: NDArray[np.float64] | None = None) -> list[Robustness]:
    """:func:`robustness` of each cage of ``tool_sets``, all labels in one batch."""
    seen = [tools_seen_from(tools, p, centre) for tools in tool_sets for p in poses]
    labels = labeller.labels(seen)
    n = len(poses)
    return [_figure(labels[k * n : (k + 1) * n], max_shift, max_turn)
            for k in range(len(tool_sets))]


def planner_robustness(labeller: ThreadedLabeller, object_disks: Disks,
                       tool_sets: Sequence[Disks], seed: int) -> list[Robustness]:
    """:func:`robustness_of_many` as a plan of seed ``seed`` measures its cages: under
    :func:`planner_poses`, about the object's centre."""
    return robustness_of_many(labeller, tool_sets, planner_poses(seed), DEFAULT_SHIFT,
                              np.radians(DEFAULT_TURN_DEG), object_centre(object_disks))


def _figure(labels: Sequence[CageLabel], max_shift: float, max_turn: float) -> Robustness:
    caged = [lab for lab in labels if lab.in_cage]
    return Robustness(
        n_poses=len(labels),
        n_in_cage=len(caged),
        n_collision=sum(lab.collision for lab in labels),
        fraction_in_cage=len(caged) / len(labels) if labels else 0.0,
        worst_q_cl=max((lab.q_cl for lab in caged), default=None),
        max_shift=float(max_shift),
        max_turn_deg=float(np.degrees(max_turn)),
    )
