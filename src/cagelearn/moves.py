"""Configurations changed by moving tools, and the check that they keep the sampler's rules.

The sampler's collision rules (:mod:`cagelearn.sampling`): every tool keeps a clearance
``> SAFETY_MARGIN`` from the object and from the other tools, and all its disks lie inside the
workspace. Moved poses are float32 like the datasets', with theta wrapped into ``[0, pi)`` (a
line of disks looks the same turned by pi). The planner refines its cages with these moves
(:mod:`cagelearn.planning.planner`), and data generation makes near-boundary training
configurations with them (``data_gen``, ``boundary_children``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from cagelearn.acquisition.transfer import collision_free
from cagelearn.geometry import WORKSPACE_HALF, Disks
from cagelearn.render import padded_tool_disks
from cagelearn.sampling import SAFETY_MARGIN, THETA_MAX, Configurations
from cagelearn.tools import ToolKind

_THETA_PERIOD = np.pi
"""A tool (a line of disks) looks the same turned by pi: poses keep theta in [0, pi)."""

BOUNDARY_SHIFT = 1.5
"""Standard deviation (units per axis) of a near-boundary move's step: about a tool radius."""
BOUNDARY_TURN = 0.3
"""Standard deviation (radians) of a near-boundary move's turn."""


def valid_configurations(object_disks: Disks, kinds: Sequence[ToolKind],
                         configs: Configurations) -> NDArray[np.bool_]:
    """``(n,)``: each configuration keeps the sampler's collision rules (module docstring)."""
    if len(configs) == 0:
        return np.zeros(0, dtype=bool)
    disks, counts = padded_tool_disks(kinds, configs.kind_ids, configs.poses)  # (n, D, 3)
    n_disks = disks.shape[1]
    present = np.arange(n_disks)[None, :] < counts[:, None]
    r = disks[..., 2]
    limit = WORKSPACE_HALF - SAFETY_MARGIN
    inside = (np.abs(disks[..., 0]) + r <= limit) & (np.abs(disks[..., 1]) + r <= limit)
    ok = np.all(inside | ~present, axis=1)
    inflated = object_disks + np.array([0.0, 0.0, SAFETY_MARGIN])  # gap > margin, not > 0
    ok &= collision_free(inflated, kinds, configs)
    owner = _disk_owners(kinds, configs.kind_ids, n_disks)  # (n, D) tool slot of each disk
    between = np.hypot(disks[:, :, None, 0] - disks[:, None, :, 0],
                       disks[:, :, None, 1] - disks[:, None, :, 1])
    between -= r[:, :, None] + r[:, None, :]
    other = (owner[:, :, None] != owner[:, None, :]) & present[:, :, None] & present[:, None, :]
    ok &= np.where(other, between, np.inf).min(axis=(1, 2)) > SAFETY_MARGIN
    return ok


def _disk_owners(kinds: Sequence[ToolKind], kind_ids: NDArray, n_disks: int) -> NDArray[np.int64]:
    """``(n, n_disks)`` the tool slot each packed disk belongs to (-1 past the last disk), in the
    order :func:`cagelearn.render.padded_tool_disks` packs them."""
    sizes = np.array([k.n_disks for k in kinds])
    per_tool = np.where(kind_ids >= 0, sizes[np.maximum(kind_ids, 0)], 0)  # (n, T)
    owner = np.full((kind_ids.shape[0], n_disks), -1, dtype=np.int64)
    for row, counts in enumerate(per_tool):
        slots = np.repeat(np.arange(kind_ids.shape[1]), counts)
        owner[row, : slots.size] = slots
    return owner


def normalize_theta(poses: NDArray[np.float32]) -> NDArray[np.float32]:
    """Poses with every theta wrapped into ``[0, pi)`` (float32)."""
    out = np.array(poses, dtype=np.float32, copy=True)
    theta = np.mod(out[..., 2].astype(np.float64), _THETA_PERIOD)
    out[..., 2] = np.minimum(theta.astype(np.float32), THETA_MAX)
    return out


def perturbed(parents: Configurations, n_children: int, shift: float, turn: float,
              rng: np.random.Generator) -> Configurations:
    """``n_children`` copies of each of ``parents`` (parent 0's children first) with one tool
    moved each, drawn uniformly among the parent's tools: its reference point by a normal step
    of standard deviation ``shift`` per axis (units), its angle by one of ``turn`` (radians).
    Padding slots stay padding. The children need not keep the collision rules
    (:func:`valid_configurations` says which do)."""
    if isinstance(n_children, bool) or not isinstance(n_children, int | np.integer) \
            or n_children < 1:
        raise ValueError(f"n_children must be a positive integer, got {n_children!r}")
    kind_ids = np.repeat(parents.kind_ids, n_children, axis=0)
    poses = np.repeat(parents.poses, n_children, axis=0).astype(np.float64)
    n = kind_ids.shape[0]
    tool = rng.integers(0, np.repeat(parents.n_tools, n_children))
    rows = np.arange(n)
    poses[rows, tool, :2] += rng.normal(0.0, shift, size=(n, 2))
    poses[rows, tool, 2] += rng.normal(0.0, turn, size=n)
    return Configurations(kind_ids, normalize_theta(poses.astype(np.float32)))


def near_boundary(object_disks: Disks, cages: Configurations, kinds: Sequence[ToolKind],
                  n_children: int, rng: np.random.Generator, shift: float = BOUNDARY_SHIFT,
                  turn: float = BOUNDARY_TURN) -> Configurations:
    """Configurations near the boundary of C_cage: the collision-free ones of ``n_children``
    :func:`perturbed` copies of each of ``cages`` (C_cage configurations around
    ``object_disks``), in the parents' order. Some stay in C_cage and some leave it."""
    children = perturbed(cages, n_children, shift, turn, rng)
    return children.subset(valid_configurations(object_disks, kinds, children))
