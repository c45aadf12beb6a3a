"""Transferring a known object's cages to a query, and judging them there.

If the query turned by ``angle`` lines up with the known object, the known object's tools
turned by ``-angle`` about the origin sit around the query as they sat around the known object.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cagelearn.acquisition.known import Cages
from cagelearn.caging import label_batch
from cagelearn.geometry import Disks, as_disks
from cagelearn.render import padded_tool_disks
from cagelearn.tools import ToolKind, tools_to_disks


def rotate_cages(cages: Cages, angle: float) -> Cages:
    """``cages`` turned counter-clockwise by ``angle`` radians about the origin."""
    c, s = np.cos(angle), np.sin(angle)
    p = cages.poses
    poses = np.stack([c * p[..., 0] - s * p[..., 1], s * p[..., 0] + c * p[..., 1],
                      p[..., 2] + angle], axis=-1)
    poses[cages.kind_ids < 0] = 0.0
    return Cages(cages.kind_ids, poses, cages.q_cl, cages.eps_col)


def transfer(cages: Cages, angle: float) -> Cages:
    """A known object's ``cages`` in the frame of a query that lines up with it when turned by
    ``angle`` (see the module docstring); labels stay those of the known object."""
    return rotate_cages(cages, -angle)


def tool_disk_list(kinds: Sequence[ToolKind], cages: Cages) -> list[Disks]:
    """Each cage's tool disks ``(M_i, 3)``."""
    return [tools_to_disks(kinds, ids, poses) for ids, poses in
            zip(cages.kind_ids, cages.poses, strict=True)]


def collision_free(object_disks: ArrayLike, kinds: Sequence[ToolKind], cages: Cages
                   ) -> NDArray[np.bool_]:
    """``(n,)``: each cage's tools keep a positive clearance from the object."""
    obj = as_disks(object_disks, "object_disks")
    if len(cages) == 0:
        return np.zeros(0, dtype=bool)
    tools, counts = padded_tool_disks(kinds, cages.kind_ids, cages.poses)  # (n, M, 3), (n,)
    gap = np.hypot(tools[:, :, None, 0] - obj[None, None, :, 0],
                   tools[:, :, None, 1] - obj[None, None, :, 1])
    gap -= tools[:, :, None, 2] + obj[None, None, :, 2]
    present = np.arange(tools.shape[1])[None, :] < counts[:, None]
    gap = np.where(present[:, :, None], gap, np.inf)
    return gap.min(axis=(1, 2)) > 0


@dataclass(frozen=True)
class CageOutcome:
    """Labels of ``n`` cages on the query (workspace units).

    Attributes:
        in_cage, collision: ``(n,)`` bool, by the labeller.
        q_cl, eps_col: ``(n,)`` the labeller's Q_cl and collision offset.
    """

    in_cage: NDArray[np.bool_]
    collision: NDArray[np.bool_]
    q_cl: NDArray[np.float64]
    eps_col: NDArray[np.float64]

    def __len__(self) -> int:
        return self.in_cage.shape[0]

    def take(self, idx: slice | NDArray[np.int64]) -> CageOutcome:
        """The outcomes selected by ``idx``."""
        return CageOutcome(self.in_cage[idx], self.collision[idx], self.q_cl[idx],
                           self.eps_col[idx])

    def verdict(self, i: int) -> str:
        """A short caption of the labeller's verdict on cage ``i``."""
        if self.collision[i]:
            return "collision"
        if self.in_cage[i]:
            return f"C_cage, Q_cl {self.q_cl[i]:.2f}"
        return "free, not caged"


def judge(object_disks: ArrayLike, kinds: Sequence[ToolKind], cages: Cages,
          **labeller_options: Any) -> CageOutcome:
    """Label ``cages`` around the query with the grid labeller (``labeller_options`` go to
    :func:`cagelearn.caging.label_batch`)."""
    labels = label_batch(object_disks, tool_disk_list(kinds, cages), method="grid",
                         **labeller_options) if len(cages) else []
    return CageOutcome(
        in_cage=np.array([lab.in_cage for lab in labels], dtype=bool),
        collision=np.array([lab.collision for lab in labels], dtype=bool),
        q_cl=np.array([lab.q_cl for lab in labels], dtype=np.float64),
        eps_col=np.array([lab.eps_col for lab in labels], dtype=np.float64),
    )
