"""Exact-at-resolution grid labeller: Q_cl as the widest escaping path over a grid of SE(2).

The object (a disk union at its identity pose) is moved over the grid of configurations
``(x, y, theta) = (i * step, j * step, k * 2 pi / n_theta)`` about its *centre* ``o`` (the centre
of the smallest circle enclosing its disks; ``theta`` is periodic, the identity is node
``(0, 0, 0)``).
Each node carries its exact clearance to the fixed tools. A best-first "widest path" flood (Prim's
order on a max-heap, 26-neighbourhood) from the identity returns the bottleneck of the best grid
path to the escape region: the grid's ``Q_cl``.

Error bound. Neighbouring nodes move any object point by at most
``d = sqrt(2) * step + rho_c * 2 pi / n_theta`` (``rho_c`` = largest distance of a disk centre from
``o``) and the clearance is 1-Lipschitz in that displacement, so the grid value is within
``d / 2`` of the continuous ``Q_cl`` both ways (proof in docs/labelling.md). ``d / 2`` is the
label's ``tolerance``; ``in_cage`` is decided with it.

Escape. A popped node ends the flood once, in one of ``N_DIRECTIONS`` fixed directions ``u``, the
rotated object lies entirely ahead of every tool disk by at least the current bottleneck ``B``:
``min_i ((R p_i + t) . u - r_i) - max_j (q_j . u + rho_j) >= B``. The grid staircase from the
node along ``u`` then keeps clearance ``>= B`` for ever. Values are capped at ``eps_col`` (no
escaping path can exceed it), and ties at the cap are broken towards that escape, so configurations
far from any cage finish after a short, almost straight walk.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize

from cagelearn.caging.flood import widest_escape, widest_escape_batch
from cagelearn.caging.grid_kernels import KEY_MASK
from cagelearn.caging.grid_reference import reference_widest_escape
from cagelearn.caging.labels import CageLabel, collision_label, decide_in_cage
from cagelearn.geometry import Disks, as_disks, clearance

DEFAULT_CELLS_PER_RADIUS: float = 32.0
"""Default translation step = object circumradius / this (about 0.44 units for radius 14)."""

N_DIRECTIONS: int = 32
"""Directions tested by the escape criterion (any finite set keeps the result exact)."""

MAX_GROUP_SIZE: int = 8
"""Object disks per bounding circle in the clearance evaluation's pruning."""

_METHOD = "grid"
_KEY_MASK = KEY_MASK


@dataclass(frozen=True)
class GridResolution:
    """Grid of SE(2) for one object.

    Attributes:
        step: translation step ``h`` (scene units).
        n_theta: rotation steps per full turn (``theta`` step ``2 pi / n_theta``).
        tolerance: error bound ``d / 2`` on ``Q_cl``, ``d = sqrt(2) h + rho_c 2 pi / n_theta``.
    """

    step: float
    n_theta: int
    tolerance: float


@dataclass(frozen=True)
class FloodResult:
    """Outcome of one grid flood.

    Attributes:
        q_cl: grid bottleneck clearance of the best escaping path (0 for a complete cage).
        complete_cage: no grid path with positive clearance reaches the escape region.
        n_popped: nodes taken off the heap.
        n_evaluated: nodes whose clearance was evaluated.
    """

    q_cl: float
    complete_cage: bool
    n_popped: int
    n_evaluated: int


def grid_resolution(
    object_disks: ArrayLike,
    cells_per_radius: float = DEFAULT_CELLS_PER_RADIUS,
    n_theta: int | None = None,
    step: float | None = None,
) -> GridResolution:
    """The grid used for ``object_disks`` (``(N, 3)``) and its error bound.

    ``step`` defaults to ``rho_obj / cells_per_radius`` with ``rho_obj`` the object's circumradius
    about its centre; ``n_theta`` to ``max(3, ceil(2 pi rho_c / step))`` with ``rho_c`` the largest
    distance of a disk centre from the centre, so one rotation step moves no disk centre farther
    than one translation step (a single disk gets 3: its clearance does not depend on theta).
    """
    _, rho_c, rho_obj = _object_frame(as_disks(object_disks, "object_disks"))
    return _resolution(rho_c, rho_obj, cells_per_radius, n_theta, step)


class GridObject:
    """One object prepared for grid labelling of many tool configurations.

    Holds the object's disks about its centre (attributes ``centre`` in scene coordinates and
    ``circumradius`` about it), rotated to every grid angle, grouped under bounding circles for
    pruning, and their support values in the escape directions.
    """

    def __init__(
        self,
        object_disks: ArrayLike,
        cells_per_radius: float = DEFAULT_CELLS_PER_RADIUS,
        n_theta: int | None = None,
        step: float | None = None,
    ) -> None:
        obj = as_disks(object_disks, "object_disks")
        self._object_disks = obj
        self.centre, rho_c, rho_obj = _object_frame(obj)
        self.circumradius = rho_obj
        self._rho_c = rho_c
        self.resolution = _resolution(rho_c, rho_obj, cells_per_radius, n_theta, step)
        local = obj.copy()
        local[:, :2] -= self.centre
        order, starts = _group_disks(local[:, :2], MAX_GROUP_SIZE)
        local = local[order]
        radii = np.ascontiguousarray(local[:, 2])
        group_centres = np.array(
            [local[a:b, :2].mean(axis=0) for a, b in itertools.pairwise(starts)]
        )
        group_radii = np.array(
            [
                np.max(np.hypot(*(local[a:b, :2] - c).T) + local[a:b, 2])
                for (a, b), c in zip(itertools.pairwise(starts), group_centres, strict=True)
            ]
        )
        angles = np.arange(self.resolution.n_theta) * (2 * np.pi / self.resolution.n_theta)
        cos, sin = np.cos(angles)[:, None], np.sin(angles)[:, None]

        def rotated(xy: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
            """``(n_theta, n)`` x and y of the points ``xy`` (``(n, 2)``) at every grid angle."""
            x = np.ascontiguousarray(cos * xy[:, 0] - sin * xy[:, 1])
            return x, np.ascontiguousarray(sin * xy[:, 0] + cos * xy[:, 1])

        rot_x, rot_y = rotated(local[:, :2])
        group_x, group_y = rotated(group_centres)
        phi = np.arange(N_DIRECTIONS) * (2 * np.pi / N_DIRECTIONS)
        # exact axis directions (cos(pi / 2) = 6e-17 would leak into the escape test)
        dir_x, dir_y = (np.where(np.abs(f(phi)) < 1e-15, 0.0, f(phi)) for f in (np.cos, np.sin))
        # support[k, u] = min_i (R(theta_k) p_i . u - r_i): the object's trailing extent along u
        proj = rot_x[:, :, None] * dir_x + rot_y[:, :, None] * dir_y
        support = np.ascontiguousarray(np.min(proj - radii[None, :, None], axis=1))
        self._kernel_object = (
            rot_x, rot_y, radii, group_x, group_y, group_radii, starts, rho_obj, support,
            dir_x, dir_y,
        )  # fmt: skip

    def flood(self, tool_disks: Disks, eps_col: float, reference: bool = False) -> FloodResult:
        """Grid bottleneck among tools ``(M, 3)``; node values are capped at ``eps_col`` (> 0).

        ``reference=True`` runs the original kernel (:mod:`cagelearn.caging.grid_reference`);
        the default fast kernel returns the same ``q_cl`` and ``complete_cage`` bit for bit
        (``n_popped`` and ``n_evaluated`` count its own, smaller, work).
        """
        tools = np.array(tool_disks, dtype=np.float64, order="C")
        tools[:, :2] -= self.centre
        if reference:
            out = reference_widest_escape(
                *self._kernel_object, tools, self.resolution.step, float(eps_col)
            )
        else:
            rot_x, rot_y, radii, gx, gy, gr, starts, rho_obj, support, dx, dy = self._kernel_object
            out = widest_escape(rot_x, rot_y, radii, gx, gy, gr, starts, rho_obj, self._rho_c,
                                support, dx, dy, tools, self.resolution.step, float(eps_col))
        q, complete, n_popped, n_eval = out
        return FloodResult(float(q), bool(complete), int(n_popped), int(n_eval))

    def label(self, tool_disks: ArrayLike, reference: bool = False) -> CageLabel:
        """Label the object at its identity pose among ``tool_disks`` (``(M, 3)``)."""
        tools = as_disks(tool_disks, "tool_disks")
        eps_col = clearance(self._object_disks, tools)
        if eps_col <= 0:
            return collision_label(eps_col, _METHOD, self.resolution.tolerance)
        result = self.flood(tools, eps_col, reference=reference)
        return self._label(result.q_cl, eps_col, result.complete_cage)

    def labels(self, tool_disks: Sequence[ArrayLike], reference: bool = False) -> list[CageLabel]:
        """:meth:`label` of each tool set ``(M_k, 3)``, in one kernel call (the same labels)."""
        if reference or not tool_disks:
            return [self.label(t, reference=reference) for t in tool_disks]
        tools = [as_disks(t, f"tool_disks[{c}]") for c, t in enumerate(tool_disks)]
        eps = batch_clearance(self._object_disks, tools)
        free = np.flatnonzero(eps > 0)
        flat = np.concatenate([tools[c] for c in free]) if free.size else np.zeros((0, 3))
        flat[:, :2] -= self.centre
        starts = np.zeros(free.size + 1, dtype=np.int64)
        starts[1:] = np.cumsum([tools[c].shape[0] for c in free])
        rot_x, rot_y, radii, gx, gy, gr, gstarts, rho_obj, support, dx, dy = self._kernel_object
        q, complete, _, _ = widest_escape_batch(
            rot_x, rot_y, radii, gx, gy, gr, gstarts, rho_obj, self._rho_c, support, dx, dy,
            np.ascontiguousarray(flat), starts, eps[free], self.resolution.step,
        )  # fmt: skip
        out = [collision_label(float(e), _METHOD, self.resolution.tolerance) for e in eps]
        for c, qc, cc in zip(free, q, complete, strict=True):
            out[c] = self._label(float(qc), float(eps[c]), bool(cc))
        return out

    def _label(self, q_cl: float, eps_col: float, complete_cage: bool) -> CageLabel:
        """The label of a collision-free configuration from its flood."""
        tol = self.resolution.tolerance
        return CageLabel(
            q_cl=q_cl,
            eps_col=eps_col,
            in_cage=decide_in_cage(q_cl, eps_col, tol),
            collision=False,
            complete_cage=complete_cage,
            method=_METHOD,
            tolerance=tol,
        )


def batch_clearance(object_disks: Disks, tool_disks: Sequence[Disks], chunk: int = 256,
                    ) -> NDArray[np.float64]:
    """:func:`cagelearn.geometry.clearance` of the object and each tool set, shape ``(n,)``.

    The same floats as one call per tool set (the same ``hypot(dx, dy) - r_i - r_j`` of every
    pair, then the minimum), in one compiled pass over the concatenated sets, ``chunk`` sets
    at a time (bounding the temporary concatenation).
    """
    out = np.empty(len(tool_disks))
    for lo in range(0, len(tool_disks), chunk):
        part = tool_disks[lo : lo + chunk]
        starts = np.zeros(len(part) + 1, dtype=np.int64)
        starts[1:] = np.cumsum([t.shape[0] for t in part])
        out[lo : lo + len(part)] = _pair_minima(object_disks, np.concatenate(part), starts)
    return out


@numba.njit(cache=True, nogil=True)
def _pair_minima(a: NDArray, b: NDArray, starts: NDArray) -> NDArray:
    """``min_ij (hypot(a_i - b_j) - r_i - r_j)`` over ``b[starts[c]:starts[c+1]]`` per set ``c``."""
    out = np.empty(starts.shape[0] - 1)
    for c in range(out.shape[0]):
        best = np.inf
        for j in range(starts[c], starts[c + 1]):
            for i in range(a.shape[0]):
                d = math.hypot(a[i, 0] - b[j, 0], a[i, 1] - b[j, 1]) - a[i, 2] - b[j, 2]
                best = min(best, d)
        out[c] = best
    return out


def label_grid_batch(
    object_disks: ArrayLike,
    tool_disks: Sequence[ArrayLike],
    cells_per_radius: float = DEFAULT_CELLS_PER_RADIUS,
    n_theta: int | None = None,
    step: float | None = None,
    reference: bool = False,
) -> list[CageLabel]:
    """Grid labels of one object (``(N, 3)`` at its identity pose) among each tool set.

    ``tool_disks`` holds one ``(M_k, 3)`` array per configuration. The object's preparation
    (rotations, pruning groups) is shared by all of them; see :func:`grid_resolution` for the
    options. Every label's ``tolerance`` is the grid's error bound on ``q_cl``.
    ``reference=True`` labels with the original flood kernel (the same labels, slower).
    """
    grid_object = GridObject(object_disks, cells_per_radius, n_theta, step)
    return grid_object.labels(tool_disks, reference=reference)


def _resolution(
    rho_c: float, rho_obj: float, cells_per_radius: float, n_theta: int | None, step: float | None
) -> GridResolution:
    """Validate the options and fill in the defaults (see :func:`grid_resolution`)."""
    if step is None:
        if not (math.isfinite(cells_per_radius) and cells_per_radius > 0):
            raise ValueError(f"cells_per_radius must be > 0, got {cells_per_radius}")
        step = rho_obj / cells_per_radius
    elif not (math.isfinite(step) and step > 0):
        raise ValueError(f"step must be > 0, got {step}")
    if n_theta is None:
        n_theta = max(3, math.ceil(2 * math.pi * rho_c / step))
    elif int(n_theta) != n_theta or not 3 <= n_theta <= _KEY_MASK:
        raise ValueError(f"n_theta must be an integer in [3, {_KEY_MASK}], got {n_theta}")
    n_theta = int(n_theta)
    d = math.sqrt(2) * step + rho_c * 2 * math.pi / n_theta
    return GridResolution(step=float(step), n_theta=n_theta, tolerance=d / 2)


def _object_frame(obj: Disks) -> tuple[NDArray[np.float64], float, float]:
    """Centre, largest centre distance ``rho_c`` and circumradius ``rho_obj`` about the centre.

    The centre is that of the smallest circle enclosing the disks (it minimises ``rho_obj`` and
    with it the error bound), found by SLSQP on ``min z s.t. |c - p_i| + r_i <= z`` from the mean
    of the disk centres; any centre would keep the labeller exact, only the bound changes.
    """
    xy, r = obj[:, :2], obj[:, 2]

    def distances(c: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.hypot(xy[:, 0] - c[0], xy[:, 1] - c[1])

    def margins(v: NDArray[np.float64]) -> NDArray[np.float64]:
        return v[2] - distances(v) - r

    def margins_jac(v: NDArray[np.float64]) -> NDArray[np.float64]:
        unit = (v[:2] - xy) / np.maximum(distances(v), 1e-300)[:, None]
        return np.column_stack([-unit, np.ones(len(xy))])

    start = xy.mean(axis=0)
    found = minimize(
        lambda v: v[2],
        np.array([*start, np.max(distances(start) + r)]),
        jac=lambda v: np.array([0.0, 0.0, 1.0]),
        constraints={"type": "ineq", "fun": margins, "jac": margins_jac},
        method="SLSQP",
        options={"ftol": 1e-12, "maxiter": 200},
    ).x[:2]
    centre = min((found, start), key=lambda c: np.max(distances(c) + r))
    dist = distances(centre)
    return centre, float(dist.max()), float(np.max(dist + r))


def _group_disks(centres: NDArray[np.float64], max_size: int) -> tuple[NDArray, NDArray]:
    """Split disk indices by median cuts along the longer axis into groups of ``<= max_size``.

    Returns the disk order (groups contiguous) and the ``(n_groups + 1,)`` group start offsets.
    """
    pending = [np.arange(len(centres))]
    groups = []
    while pending:
        idx = pending.pop()
        if len(idx) <= max_size:
            groups.append(idx)
            continue
        pts = centres[idx]
        axis = int(np.argmax(np.ptp(pts, axis=0)))
        idx = idx[np.argsort(pts[:, axis], kind="stable")]
        pending += [idx[len(idx) // 2 :], idx[: len(idx) // 2]]
    order = np.concatenate(groups)
    starts = np.cumsum([0] + [len(g) for g in groups]).astype(np.int64)
    return order, starts
