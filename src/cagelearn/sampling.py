"""Sampling caging-tool configurations around an object (datasets PC-general and PC-band).

A configuration is 1..``MAX_TOOLS`` tools (3 or 4 by default), each a :class:`ToolKind` at a pose
``(x, y, theta)`` (reference point = centre of the line of disks, ``theta`` in ``[0, pi)``), around
an object given as a disk union at its identity pose. Modes:

* ``"general"`` (PC-general): reference points uniform over the workspace ``[-32, 32]^2``.
* ``"band"`` (PC-band): reference points uniform over the grasping band (paper Def. 4):
  ``dis_min <= d_O(x) < dis_max``, ``d_O(x) = min_i(|x - p_i| - r_i)``, see :func:`band_limits`.

Tools are added one at a time (random sequential addition): each tool's pose is drawn uniformly
(reference point as above, ``theta`` uniform) and rejected until it keeps a clearance
``> SAFETY_MARGIN`` to the object and to the tools placed before it and all its disks lie inside
the workspace. Every check runs on the float32-rounded poses that are returned.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cagelearn.geometry import WORKSPACE_HALF, Disks, as_disks, signed_distance
from cagelearn.tools import ToolKind, tools_to_disks

MAX_TOOLS: int = 4
"""Tool slots per configuration; unused slots are padding (kind id -1, pose 0)."""

MODES: tuple[str, ...] = ("general", "band")

DEFAULT_GAMMA: float = 6.0
"""Band width factor ``gamma`` of the paper (``dis_max - dis_min = ct_d * gamma / 2``)."""

SAFETY_MARGIN: float = 1e-9
"""Accepted placements keep every clearance (tool-object, tool-tool, tool-workspace border)
``> SAFETY_MARGIN`` workspace units, so ``clearance > 0`` holds for any evaluation order of the
float32-derived disks (rounding errors are ~1e-14 units)."""

THETA_MAX = np.nextafter(np.float32(np.pi), np.float32(0.0))
"""Largest float32 below pi: float32 rounding must keep ``theta < pi``."""

_CELL: float = 0.5
"""Side of the cells over which the object distance is bounded (workspace units)."""

_CHUNK: int = 4096
"""Points per block of exact signed-distance evaluation (bounds memory to ~4096 x N)."""

_MAX_CANDIDATES: int = 1 << 17
"""Most candidate tools drawn per rejection round."""

_MAX_OVERSAMPLING: int = 64
"""Most candidates per pending configuration and round."""


@dataclass(frozen=True)
class Configurations:
    """``n`` tool configurations around one object.

    Attributes:
        kind_ids: ``(n, MAX_TOOLS)`` int8 indices into a tuple of :class:`ToolKind`; -1 = no tool.
        poses: ``(n, MAX_TOOLS, 3)`` float32 ``x, y, theta`` per tool (workspace units, radians);
            0 where the slot is padding.
    """

    kind_ids: NDArray[np.int8]
    poses: NDArray[np.float32]

    def __post_init__(self) -> None:
        ids, poses = np.asarray(self.kind_ids), np.asarray(self.poses)
        if ids.dtype != np.int8 or ids.ndim != 2 or ids.shape[1] != MAX_TOOLS:
            raise ValueError(
                f"kind_ids must be int8 of shape (n, {MAX_TOOLS}); got {ids.dtype} {ids.shape}"
            )
        if poses.dtype != np.float32 or poses.shape != (*ids.shape, 3):
            raise ValueError(
                f"poses must be float32 of shape {(*ids.shape, 3)}; got {poses.dtype} {poses.shape}"
            )

    def __len__(self) -> int:
        return int(self.kind_ids.shape[0])

    @property
    def n_tools(self) -> NDArray[np.intp]:
        """Number of tools of each configuration, shape ``(n,)``."""
        return np.count_nonzero(self.kind_ids >= 0, axis=1)

    def tool_disks(self, i: int, kinds: Sequence[ToolKind]) -> Disks:
        """All tool disks of configuration ``i``, ``(M, 3)`` float64, from the float32 poses."""
        return tools_to_disks(kinds, self.kind_ids[i], self.poses[i].astype(np.float64))

    def all_tool_disks(self, kinds: Sequence[ToolKind]) -> list[Disks]:
        """:meth:`tool_disks` of every configuration (the same floats), made in one pass."""
        table = _ToolTable(kinds)
        ids = self.kind_ids.astype(np.intp)
        pose = self.poses.astype(np.float64)
        off = table.offsets[np.maximum(ids, 0)]  # (n, MAX_TOOLS, D); same arithmetic as ToolKind
        x = pose[..., 0, None] + np.cos(pose[..., 2])[..., None] * off
        y = pose[..., 1, None] + np.sin(pose[..., 2])[..., None] * off
        r = np.broadcast_to(table.radius[np.maximum(ids, 0)][..., None], off.shape)
        valid = (ids[..., None] >= 0) & (np.arange(table.max_disks) < table.n_disks[ids][..., None])
        flat = np.column_stack([x[valid], y[valid], r[valid]])
        return np.split(flat, np.cumsum(valid.sum(axis=(1, 2)))[:-1])

    def subset(self, idx: int | slice | ArrayLike) -> Configurations:
        """The configurations selected by ``idx`` (integer indices, a boolean mask or a slice)."""
        if not isinstance(idx, slice):
            idx = np.atleast_1d(np.asarray(idx))
        return Configurations(self.kind_ids[idx], self.poses[idx])

    @staticmethod
    def concat(parts: Sequence[Configurations]) -> Configurations:
        """All configurations of ``parts`` in order (an empty sequence gives ``n = 0``)."""
        if not parts:
            return Configurations(
                np.zeros((0, MAX_TOOLS), np.int8), np.zeros((0, MAX_TOOLS, 3), np.float32)
            )
        return Configurations(
            np.concatenate([p.kind_ids for p in parts]), np.concatenate([p.poses for p in parts])
        )


def band_limits(
    a_e: float, tool_diameter: float, gamma: float = DEFAULT_GAMMA
) -> tuple[float, float]:
    """Grasping-band distances ``(dis_min, dis_max)`` of paper Def. 4, in workspace units.

    ``dis_min = ct_d (1 + beta) / 2`` with ``beta = a_e``, ``dis_max = dis_min + ct_d gamma / 2``.
    """
    if not 0.0 <= a_e < 1.0:
        raise ValueError(f"a_e must lie in [0, 1), got {a_e}")
    if not tool_diameter > 0:
        raise ValueError(f"tool_diameter must be > 0, got {tool_diameter}")
    if not gamma > 0:
        raise ValueError(f"gamma must be > 0, got {gamma}")
    dis_min = 0.5 * tool_diameter * (1.0 + a_e)
    return dis_min, dis_min + 0.5 * tool_diameter * gamma


def in_band(
    points: ArrayLike, object_disks: ArrayLike, dis_min: float, dis_max: float
) -> NDArray[np.bool_]:
    """Whether ``points`` (shape ``(..., 2)``) satisfy ``dis_min <= d_O(x) < dis_max``.

    ``d_O`` is :func:`cagelearn.geometry.signed_distance` to ``object_disks``; returns shape
    ``points.shape[:-1]``.
    """
    p = np.asarray(points, dtype=np.float64)
    if p.ndim == 0 or p.shape[-1] != 2:
        raise ValueError(f"points must have shape (..., 2); got shape {p.shape}")
    d = _object_distance(p.reshape(-1, 2), as_disks(object_disks, "object_disks"))
    return ((d >= dis_min) & (d < dis_max)).reshape(p.shape[:-1])


def sample_configurations(
    object_disks: ArrayLike,
    n: int,
    *,
    mode: Literal["general", "band"],
    kinds: Sequence[ToolKind],
    rng: np.random.Generator,
    a_e: float = 0.0,
    n_tools: Sequence[int] = (3, 4),
    gamma: float = DEFAULT_GAMMA,
    kind_weights: Sequence[float] | None = None,
    max_rounds: int = 1000,
) -> Configurations:
    """Sample ``n`` collision-free tool configurations around ``object_disks`` (``(N, 3)``).

    The number of tools is drawn uniformly from ``n_tools``, each tool's kind from ``kinds``
    (uniformly, or with probabilities proportional to ``kind_weights``); then the tools are
    placed slot by slot by rejection (see the module docstring). In ``"band"`` mode ``a_e`` is
    the object's approximation error (``beta`` of Def. 4), ``gamma`` the band width factor and
    ``ct_d`` the largest diameter in ``kinds``. ``max_rounds`` bounds the rejection rounds per
    slot; a ValueError says which tool could not be placed.
    """
    obj = as_disks(object_disks, "object_disks")
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n <= 0:
        raise ValueError(f"n must be a positive integer, got {n!r}")
    if mode not in MODES:
        raise ValueError(f"unknown mode {mode!r}; choose one of {MODES}")
    if not kinds:
        raise ValueError("kinds is empty: at least one tool kind is needed")
    counts_allowed = np.asarray(n_tools)
    if (
        counts_allowed.ndim != 1
        or counts_allowed.size == 0
        or not np.issubdtype(counts_allowed.dtype, np.integer)
    ):
        raise ValueError(f"n_tools must be a non-empty sequence of ints, got {n_tools!r}")
    if np.any((counts_allowed < 1) | (counts_allowed > MAX_TOOLS)):
        raise ValueError(f"n_tools values must lie in 1..{MAX_TOOLS}, got {list(n_tools)}")
    if max_rounds < 1:
        raise ValueError(f"max_rounds must be >= 1, got {max_rounds}")
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    weights = _kind_probabilities(kind_weights, len(kinds))
    dis_min, dis_max = band_limits(a_e, max(k.diameter for k in kinds), gamma)

    field = _DistanceBounds(obj)
    sampler: _ReferenceSampler = (
        _BandSampler(field, dis_min, dis_max) if mode == "band" else _WorkspaceSampler()
    )
    table = _ToolTable(kinds)
    counts = rng.choice(counts_allowed.astype(np.int64), size=n)
    kind_ids = rng.choice(len(kinds), size=(n, MAX_TOOLS), p=weights).astype(np.int8)
    kind_ids[np.arange(MAX_TOOLS)[None, :] >= counts[:, None]] = -1
    placed = _PlacedTools(n, table.max_disks)
    for slot in range(MAX_TOOLS):
        _fill_slot(slot, kind_ids, placed, table, sampler, field, rng, max_rounds)
    return Configurations(kind_ids, placed.poses)


def _kind_probabilities(kind_weights: Sequence[float] | None, n_kinds: int) -> NDArray:
    """Normalised kind probabilities, shape ``(n_kinds,)``."""
    if kind_weights is None:
        return np.full(n_kinds, 1.0 / n_kinds)
    w = np.asarray(kind_weights, dtype=np.float64)
    if w.shape != (n_kinds,) or not np.all(np.isfinite(w)) or np.any(w < 0) or w.sum() <= 0:
        raise ValueError(
            f"kind_weights must be {n_kinds} finite values >= 0 with a positive sum, "
            f"got {list(kind_weights)}"
        )
    return w / w.sum()


def _object_distance(points: NDArray[np.float64], obj: Disks) -> NDArray[np.float64]:
    """Exact :func:`signed_distance` of ``points`` ``(P, 2)`` to ``obj``, in blocks of points."""
    out = np.empty(points.shape[0])
    for start in range(0, points.shape[0], _CHUNK):
        out[start : start + _CHUNK] = signed_distance(points[start : start + _CHUNK], obj)
    return out


class _DistanceBounds:
    """Bounds on the object distance ``d_O`` over the square cells of a grid on the workspace.

    For a cell of centre ``c`` and half-diagonal ``h``, ``d_O(c) - h <= d_O(x) <= d_O(c) + h``
    (``d_O`` is 1-Lipschitz). A bound decides only when it clears the threshold by
    ``SAFETY_MARGIN`` (far above rounding); the other points get the exact :func:`signed_distance`.
    So an accepted point passes the exact test too, and the decisions differ from the exact ones
    at most for points within rounding error of a threshold.
    """

    def __init__(self, obj: Disks, cell: float = _CELL) -> None:
        self.obj = obj
        self.cell = cell
        self.size = round(2 * WORKSPACE_HALF / cell)
        centres = -WORKSPACE_HALF + cell * (np.arange(self.size) + 0.5)
        cx, cy = np.meshgrid(centres, centres)  # [row = y index, col = x index]
        d = _object_distance(np.column_stack([cx.ravel(), cy.ravel()]), obj)
        half_diagonal = cell * np.sqrt(0.5)
        self.lower = d - half_diagonal  # flat (size * size,)
        self.upper = d + half_diagonal
        self.centres = centres

    def cell_index(self, x: NDArray, y: NDArray) -> tuple[NDArray[np.intp], NDArray[np.bool_]]:
        """Flat cell index of each point and whether the point lies on the grid."""
        col = np.floor((x + WORKSPACE_HALF) / self.cell).astype(np.intp)
        row = np.floor((y + WORKSPACE_HALF) / self.cell).astype(np.intp)
        on_grid = (col >= 0) & (col < self.size) & (row >= 0) & (row < self.size)
        return np.where(on_grid, row * self.size + col, 0), on_grid

    def clear_of(self, x: NDArray, y: NDArray, radius: NDArray) -> NDArray[np.bool_]:
        """Whether disks at ``(x, y)`` (1-D) of ``radius`` keep ``d_O - radius > SAFETY_MARGIN``."""
        idx, on_grid = self.cell_index(x, y)
        clear = on_grid & (self.lower[idx] - radius > SAFETY_MARGIN)
        undecided = np.flatnonzero(
            ~clear & ~(on_grid & (self.upper[idx] - radius <= SAFETY_MARGIN))
        )
        if undecided.size:
            d = _object_distance(np.column_stack([x[undecided], y[undecided]]), self.obj)
            clear[undecided] = d - radius[undecided] > SAFETY_MARGIN
        return clear


class _ReferenceSampler(Protocol):
    """Where tool reference points are drawn from: a proposal and an exact acceptance test."""

    def draw(self, rng: np.random.Generator, m: int) -> NDArray[np.float64]: ...

    def accept(self, xy: NDArray[np.float64]) -> NDArray[np.bool_]: ...


class _WorkspaceSampler:
    """Reference points uniform over the workspace square (PC-general)."""

    def draw(self, rng: np.random.Generator, m: int) -> NDArray[np.float64]:
        """``(m, 2)`` candidate reference points."""
        return rng.uniform(-WORKSPACE_HALF, WORKSPACE_HALF, size=(m, 2))

    def accept(self, xy: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Every point of the workspace is a valid reference point."""
        return np.ones(xy.shape[0], dtype=bool)


class _BandSampler:
    """Reference points uniform over the grasping band (PC-band).

    Candidates are uniform over the union of the grid cells that may meet the band (equal-area
    cells, each drawn with equal probability, then a uniform point inside it) and are accepted by
    the exact band test, so accepted points are uniform over the band.
    """

    def __init__(self, field: _DistanceBounds, dis_min: float, dis_max: float) -> None:
        self.field, self.dis_min, self.dis_max = field, dis_min, dis_max
        cells = np.flatnonzero((field.lower < dis_max) & (field.upper >= dis_min))
        if cells.size == 0:
            raise ValueError(
                f"the grasping band [{dis_min:g}, {dis_max:g}) of the object lies outside the "
                f"workspace [-{WORKSPACE_HALF:g}, {WORKSPACE_HALF:g}]^2"
            )
        row, col = np.divmod(cells, field.size)
        self.corners = np.column_stack([field.centres[col], field.centres[row]]) - 0.5 * field.cell

    def draw(self, rng: np.random.Generator, m: int) -> NDArray[np.float64]:
        """``(m, 2)`` candidate reference points, uniform over the candidate cells."""
        corner = self.corners[rng.integers(self.corners.shape[0], size=m)]
        return corner + self.field.cell * rng.random((m, 2))

    def accept(self, xy: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Exact band test ``dis_min <= d_O < dis_max``; the cell bounds decide where they can."""
        f = self.field
        idx, on_grid = f.cell_index(xy[:, 0], xy[:, 1])
        lower, upper, margin = f.lower[idx], f.upper[idx], SAFETY_MARGIN
        inside = on_grid & (lower >= self.dis_min + margin) & (upper < self.dis_max - margin)
        outside = on_grid & ((lower >= self.dis_max + margin) | (upper < self.dis_min - margin))
        undecided = np.flatnonzero(~inside & ~outside)
        if undecided.size:
            inside[undecided] = in_band(xy[undecided], f.obj, self.dis_min, self.dis_max)
        return inside


class _ToolTable:
    """Per-kind disk offsets along the tool axis, padded to ``max_disks`` by repeating the last."""

    def __init__(self, kinds: Sequence[ToolKind]) -> None:
        self.max_disks = max(k.n_disks for k in kinds)
        self.offsets = np.zeros((len(kinds), self.max_disks))
        for i, kind in enumerate(kinds):
            off = kind.local_disks()[:, 0]
            self.offsets[i] = np.concatenate([off, np.full(self.max_disks - off.size, off[-1])])
        self.n_disks = np.array([k.n_disks for k in kinds])
        self.radius = np.array([k.diameter / 2 for k in kinds])
        self.half_extent = np.array([k.half_extent for k in kinds])


class _PlacedTools:
    """The tools placed so far: float32 poses and the float64 disks derived from them."""

    def __init__(self, n: int, max_disks: int) -> None:
        self.poses = np.zeros((n, MAX_TOOLS, 3), np.float32)
        self.cx = np.zeros((n, MAX_TOOLS, max_disks))
        self.cy = np.zeros((n, MAX_TOOLS, max_disks))
        self.radius = np.zeros((n, MAX_TOOLS))
        self.half_extent = np.zeros((n, MAX_TOOLS))


@dataclass
class _Candidates:
    """Candidate tools: float32 poses ``(m, 3)``, disk centres ``(m, D)``, radius, half extent."""

    poses: NDArray[np.float32]
    cx: NDArray[np.float64]
    cy: NDArray[np.float64]
    radius: NDArray[np.float64]
    half_extent: NDArray[np.float64]
    valid: NDArray[np.bool_]  # (m, D): disk j exists for the candidate's kind


def _draw_candidates(
    kind: NDArray[np.int8], table: _ToolTable, sampler: _ReferenceSampler, rng: np.random.Generator
) -> _Candidates:
    """Candidate poses for tools of ``kind`` ``(m,)``, rounded to float32, with their disks."""
    m = kind.shape[0]
    xy = sampler.draw(rng, m).astype(np.float32)
    theta = np.minimum(rng.uniform(0.0, np.pi, size=m).astype(np.float32), THETA_MAX)
    poses = np.column_stack([xy, theta])
    x, y, t = (poses[:, j].astype(np.float64) for j in range(3))
    off = table.offsets[kind]
    # Same arithmetic as ToolKind.disks: x + cos(theta) * offset.
    cx = x[:, None] + np.cos(t)[:, None] * off
    cy = y[:, None] + np.sin(t)[:, None] * off
    valid = np.arange(table.max_disks)[None, :] < table.n_disks[kind][:, None]
    return _Candidates(poses, cx, cy, table.radius[kind], table.half_extent[kind], valid)


def _acceptable(
    cand: _Candidates,
    owner: NDArray[np.intp],
    slot: int,
    placed: _PlacedTools,
    sampler: _ReferenceSampler,
    field: _DistanceBounds,
) -> NDArray[np.bool_]:
    """Which candidates (tool ``slot`` of configurations ``owner``) satisfy every rule."""
    r = cand.radius[:, None]
    limit = WORKSPACE_HALF - SAFETY_MARGIN
    ok = np.all((np.abs(cand.cx) + r <= limit) & (np.abs(cand.cy) + r <= limit), axis=1)
    ok[ok] = sampler.accept(cand.poses[ok, :2].astype(np.float64))
    rows, cols = np.nonzero(cand.valid & ok[:, None])
    clear = field.clear_of(cand.cx[rows, cols], cand.cy[rows, cols], cand.radius[rows])
    ok &= np.bincount(rows[~clear], minlength=ok.size) == 0
    for other in range(slot):
        _reject_tool_overlaps(cand, owner, placed, other, ok)
    return ok


def _reject_tool_overlaps(
    cand: _Candidates,
    owner: NDArray[np.intp],
    placed: _PlacedTools,
    other: int,
    ok: NDArray[np.bool_],
) -> None:
    """Clear ``ok`` where a candidate comes within ``SAFETY_MARGIN`` of its tool ``other``."""
    px, py = placed.cx[owner, other], placed.cy[owner, other]
    # Every disk lies within half_extent of its tool's reference point (triangle inequality).
    ref_gap = np.hypot(
        cand.poses[:, 0].astype(np.float64) - placed.poses[owner, other, 0],
        cand.poses[:, 1].astype(np.float64) - placed.poses[owner, other, 1],
    )
    reach = cand.half_extent + placed.half_extent[owner, other] + 2 * SAFETY_MARGIN
    close = np.flatnonzero(ok & (ref_gap <= reach))
    if close.size == 0:
        return
    d = np.hypot(
        cand.cx[close, :, None] - px[close, None, :], cand.cy[close, :, None] - py[close, None, :]
    )
    gap = d - cand.radius[close, None, None] - placed.radius[owner[close], other, None, None]
    ok[close] = np.min(gap, axis=(1, 2)) > SAFETY_MARGIN


def _fill_slot(
    slot: int,
    kind_ids: NDArray[np.int8],
    placed: _PlacedTools,
    table: _ToolTable,
    sampler: _ReferenceSampler,
    field: _DistanceBounds,
    rng: np.random.Generator,
    max_rounds: int,
) -> None:
    """Place tool ``slot`` of every configuration that has one, by rounds of bulk rejection."""
    pending = np.flatnonzero(kind_ids[:, slot] >= 0)
    per_config = 1
    for _ in range(max_rounds):
        if pending.size == 0:
            return
        owner = np.repeat(pending, per_config)
        cand = _draw_candidates(kind_ids[owner, slot], table, sampler, rng)
        ok = _acceptable(cand, owner, slot, placed, sampler, field)
        hits = ok.reshape(pending.size, per_config)
        done = np.flatnonzero(hits.any(axis=1))
        pick = done * per_config + np.argmax(hits[done], axis=1)
        rows = pending[done]
        placed.poses[rows, slot] = cand.poses[pick]
        placed.cx[rows, slot], placed.cy[rows, slot] = cand.cx[pick], cand.cy[pick]
        placed.radius[rows, slot] = cand.radius[pick]
        placed.half_extent[rows, slot] = cand.half_extent[pick]
        pending = np.delete(pending, done)
        rate = max(ok.mean(), 1.0 / _MAX_OVERSAMPLING)
        per_config = int(
            min(
                np.ceil(1.5 / rate),
                _MAX_OVERSAMPLING,
                max(1, _MAX_CANDIDATES // max(pending.size, 1)),
            )
        )
    if pending.size:
        raise ValueError(
            f"could not place tool {slot} (kind id {kind_ids[pending[0], slot]}) for "
            f"{pending.size} of {kind_ids.shape[0]} configurations after max_rounds={max_rounds} "
            "rounds of rejection: the tools are too big (or too many) to fit the free space "
            "around this object"
        )
