"""How a verified cage holds when the object is not quite where it was seen.

The object's pose is perturbed by seeded draws, uniform in ``±max_shift`` units per axis and
``±max_turn`` about the object's origin; moving the object by ``(R, t)`` with the tools fixed is
the same configuration as moving the tools by ``(R, t)^-1`` with the object fixed, so one
labeller serves every pose.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from cagelearn.geometry import Disks, rotation_matrix
from cagelearn.planning.labelling import ThreadedLabeller
from cagelearn.planning.result import Robustness

DEFAULT_POSES: int = 8
DEFAULT_SHIFT: float = 1.0
"""Units per axis (one pixel of the 64x64 network input)."""
DEFAULT_TURN_DEG: float = 5.0


def object_poses(n_poses: int, max_shift: float, max_turn: float, rng: np.random.Generator
                 ) -> NDArray[np.float64]:
    """``(n_poses, 3)`` object poses ``dx, dy, dtheta``, uniform in the box."""
    return np.column_stack([
        rng.uniform(-max_shift, max_shift, size=(n_poses, 2)),
        rng.uniform(-max_turn, max_turn, size=n_poses),
    ])


def tools_seen_from(tool_disks: Disks, pose: NDArray[np.float64]) -> Disks:
    """The tools ``(M, 3)`` in the frame of the object moved to ``pose`` (``dx, dy, dtheta``):
    ``R^T (q - t)``."""
    out = np.array(tool_disks, dtype=np.float64, copy=True)
    out[:, :2] = (out[:, :2] - pose[:2]) @ rotation_matrix(float(pose[2]))
    return out


def robustness(labeller: ThreadedLabeller, tool_disks: Disks, poses: NDArray[np.float64],
               max_shift: float, max_turn: float) -> Robustness:
    """Re-label the cage ``tool_disks`` with the object at each of ``poses`` (``(P, 3)``)."""
    labels = labeller.labels([tools_seen_from(tool_disks, p) for p in poses])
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
