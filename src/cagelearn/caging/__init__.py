"""Labelling configurations with Q_cl and C_cage membership.

``label(object_disks, tool_disks, method="grid")`` is the one entry point; ``method="rrt"`` runs
the paper's Alg. 1 (bisection over OMPL RRT escape queries), ``method="grid"`` the exact-at-
resolution bottleneck flood over a grid of (x, y, theta).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from numpy.typing import ArrayLike

from cagelearn.caging.labels import CageLabel
from cagelearn.geometry import as_disks

METHODS = ("grid", "rrt")

__all__ = ["METHODS", "CageLabel", "label", "label_batch"]


def label(
    object_disks: ArrayLike, tool_disks: ArrayLike, method: str = "grid", **options: Any
) -> CageLabel:
    """Label one configuration: the object (``(N, 3)`` disks at the pose given) among the tools.

    ``options`` go to the labeller (see ``cagelearn.caging.grid`` and ``cagelearn.caging.rrt``).
    """
    return label_batch(object_disks, [tool_disks], method=method, **options)[0]


def label_batch(
    object_disks: ArrayLike,
    tool_disks: Sequence[ArrayLike],
    method: str = "grid",
    **options: Any,
) -> list[CageLabel]:
    """Label many configurations of one object: one ``(M_k, 3)`` tool-disk array each."""
    obj = as_disks(object_disks, "object_disks")
    tools = [as_disks(t, f"tool_disks[{k}]") for k, t in enumerate(tool_disks)]
    if method == "grid":
        from cagelearn.caging.grid import label_grid_batch

        return label_grid_batch(obj, tools, **options)
    if method == "rrt":
        from cagelearn.caging.rrt import label_rrt_batch

        return label_rrt_batch(obj, tools, **options)
    raise ValueError(f"unknown labelling method {method!r}; choose one of {METHODS}")
