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

from cagelearn.caging.labels import CageLabel, collision_label, decide_in_cage
from cagelearn.geometry import Disks, as_disks, clearance

DEFAULT_CELLS_PER_RADIUS: float = 32.0
"""Default translation step = object circumradius / this (about 0.44 units for radius 14)."""

N_DIRECTIONS: int = 32
"""Directions tested by the escape criterion (any finite set keeps the result exact)."""

MAX_GROUP_SIZE: int = 8
"""Object disks per bounding circle in the clearance evaluation's pruning."""

_METHOD = "grid"
_KEY_BITS = 20  # bits per node index field: i and j in [-2^19, 2^19), k < 2^20
_KEY_OFFSET = 1 << (_KEY_BITS - 1)
_KEY_MASK = (1 << _KEY_BITS) - 1
_EMPTY = -1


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

    def flood(self, tool_disks: Disks, eps_col: float) -> FloodResult:
        """Grid bottleneck among tools ``(M, 3)``; node values are capped at ``eps_col`` (> 0)."""
        tools = np.array(tool_disks, dtype=np.float64, order="C")
        tools[:, :2] -= self.centre
        q, complete, n_popped, n_eval = _widest_escape(
            *self._kernel_object, tools, self.resolution.step, float(eps_col)
        )
        return FloodResult(float(q), bool(complete), int(n_popped), int(n_eval))

    def label(self, tool_disks: ArrayLike) -> CageLabel:
        """Label the object at its identity pose among ``tool_disks`` (``(M, 3)``)."""
        tools = as_disks(tool_disks, "tool_disks")
        tol = self.resolution.tolerance
        eps_col = clearance(self._object_disks, tools)
        if eps_col <= 0:
            return collision_label(eps_col, _METHOD, tol)
        result = self.flood(tools, eps_col)
        return CageLabel(
            q_cl=result.q_cl,
            eps_col=eps_col,
            in_cage=decide_in_cage(result.q_cl, eps_col, tol),
            collision=False,
            complete_cage=result.complete_cage,
            method=_METHOD,
            tolerance=tol,
        )


def label_grid_batch(
    object_disks: ArrayLike,
    tool_disks: Sequence[ArrayLike],
    cells_per_radius: float = DEFAULT_CELLS_PER_RADIUS,
    n_theta: int | None = None,
    step: float | None = None,
) -> list[CageLabel]:
    """Grid labels of one object (``(N, 3)`` at its identity pose) among each tool set.

    ``tool_disks`` holds one ``(M_k, 3)`` array per configuration. The object's preparation
    (rotations, pruning groups) is shared by all of them; see :func:`grid_resolution` for the
    options. Every label's ``tolerance`` is the grid's error bound on ``q_cl``.
    """
    grid_object = GridObject(object_disks, cells_per_radius, n_theta, step)
    return [grid_object.label(t) for t in tool_disks]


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


@numba.njit(cache=True, nogil=True, inline="always")
def _column_key(i: int, j: int) -> int:
    return ((i + _KEY_OFFSET) << _KEY_BITS) | (j + _KEY_OFFSET)


@numba.njit(cache=True, nogil=True, inline="always")
def _node_key(i: int, j: int, k: int) -> int:
    return (_column_key(i, j) << _KEY_BITS) | k


@numba.njit(cache=True, nogil=True, inline="always")
def _hash(key: int, mask: int) -> int:
    """Fibonacci hashing (multiplier 0x9E3779B97F4A7C15 as int64, wrapping): bits 32.. of key*C."""
    return ((key * np.int64(-7046029254386353131)) >> 32) & mask


@numba.njit(cache=True, nogil=True)
def _column_slot(col_keys, column, mask) -> int:
    """Slot of ``column`` (an ``(i, j)`` key) in the open-addressing table, or its empty slot."""
    slot = _hash(column, mask)
    while col_keys[slot] != column and col_keys[slot] != _EMPTY:
        slot = (slot + 1) & mask
    return slot


@numba.njit(cache=True, nogil=True)
def _column_row(col_keys, col_rows, column, n_columns):
    """Row of the theta bitset of ``column``, adding it as row ``n_columns`` if new.

    Returns ``(row, n_columns)``; the caller keeps the table at most half full.
    """
    slot = _column_slot(col_keys, column, col_keys.shape[0] - 1)
    if col_keys[slot] == _EMPTY:
        col_keys[slot] = column
        col_rows[slot] = n_columns
        n_columns += 1
    return col_rows[slot], n_columns


@numba.njit(cache=True, nogil=True)
def _grow_columns(col_keys, col_rows):
    """The same column table in twice the capacity."""
    keys = np.full(2 * col_keys.shape[0], _EMPTY, dtype=np.int64)
    rows = np.empty(2 * col_keys.shape[0], dtype=np.int64)
    for slot in range(col_keys.shape[0]):
        if col_keys[slot] != _EMPTY:
            new = _column_slot(keys, col_keys[slot], keys.shape[0] - 1)
            keys[new], rows[new] = col_keys[slot], col_rows[slot]
    return keys, rows


@numba.njit(cache=True, nogil=True, inline="always")
def _above(pa, sa, pb, sb) -> bool:
    """Heap order: by value, ties broken by escape score."""
    return pa > pb or (pa == pb and sa > sb)


@numba.njit(cache=True, nogil=True)
def _heap_push(val, score, key, pair, n, v, s, kk, pp) -> None:
    i = n
    while i > 0:
        parent = (i - 1) >> 1
        if not _above(v, s, val[parent], score[parent]):
            break
        val[i], score[i], key[i], pair[i] = val[parent], score[parent], key[parent], pair[parent]
        i = parent
    val[i], score[i], key[i], pair[i] = v, s, kk, pp


@numba.njit(cache=True, nogil=True)
def _heap_pop_root(val, score, key, pair, n) -> None:
    """Remove the root of a heap of ``n`` entries (the caller reads it first)."""
    n -= 1
    v, s, kk, pp = val[n], score[n], key[n], pair[n]
    i = 0
    while True:
        child = 2 * i + 1
        if child >= n:
            break
        if child + 1 < n and _above(val[child + 1], score[child + 1], val[child], score[child]):
            child += 1
        if not _above(val[child], score[child], v, s):
            break
        val[i], score[i], key[i], pair[i] = val[child], score[child], key[child], pair[child]
        i = child
    val[i], score[i], key[i], pair[i] = v, s, kk, pp


@numba.njit(cache=True, nogil=True)
def _grow(a):
    out = np.empty(2 * a.shape[0], dtype=a.dtype)
    out[: a.shape[0]] = a
    return out


@numba.njit(cache=True, nogil=True)
def _clearance_at(tx, ty, k, rot_x, rot_y, radii, gx, gy, gr, gstarts, rho_obj, tools, cap, hint):
    """Exact clearance of the object at node ``(tx, ty, k)``, or ``cap`` if it is ``>= cap``.

    Returns ``(value, pair)`` with ``pair = i * M + j`` the closest object/tool disk pair (-1 when
    the value is the cap). ``hint`` is a pair tried first to tighten the pruning bound. Stops early
    at values ``<= 0`` (collision).
    """
    n_tools = tools.shape[0]
    best = cap
    best_pair = -1
    if hint >= 0:
        i, j = hint // n_tools, hint % n_tools
        d = math.hypot(tx + rot_x[k, i] - tools[j, 0], ty + rot_y[k, i] - tools[j, 1])
        d -= radii[i] + tools[j, 2]
        if d < best:
            best, best_pair = d, hint
            if best <= 0:
                return best, best_pair
    for j in range(n_tools):
        qx, qy, qr = tools[j, 0] - tx, tools[j, 1] - ty, tools[j, 2]
        reach = best + qr + rho_obj
        if qx * qx + qy * qy >= reach * reach:
            continue
        for g in range(gr.shape[0]):
            dx, dy = qx - gx[k, g], qy - gy[k, g]
            reach = best + qr + gr[g]
            if dx * dx + dy * dy >= reach * reach:
                continue
            for i in range(gstarts[g], gstarts[g + 1]):
                dx, dy = qx - rot_x[k, i], qy - rot_y[k, i]
                reach = best + qr + radii[i]
                d2 = dx * dx + dy * dy
                if d2 < reach * reach:
                    best = math.sqrt(d2) - qr - radii[i]
                    best_pair = i * n_tools + j
                    if best <= 0:
                        return best, best_pair
    return best, best_pair


@numba.njit(cache=True, nogil=True)
def _escape_score(tx, ty, k, support, dir_x, dir_y, tool_support):
    """Largest gap, over the escape directions, between the object and all tools behind it."""
    score = -np.inf
    for u in range(dir_x.shape[0]):
        s = tx * dir_x[u] + ty * dir_y[u] + support[k, u] - tool_support[u]
        score = max(score, s)
    return score


@numba.njit(cache=True, nogil=True)
def _widest_escape(
    rot_x, rot_y, radii, gx, gy, gr, gstarts, rho_obj, support, dir_x, dir_y, tools, step, cap
):
    """Prim-order widest-path flood from node (0, 0, 0); see the module docstring.

    Returns ``(q_cl, complete_cage, n_popped, n_evaluated)``.
    """
    n_theta = rot_x.shape[0]
    n_dir = dir_x.shape[0]
    tool_support = np.empty(n_dir)
    for u in range(n_dir):
        tool_support[u] = np.max(tools[:, 0] * dir_x[u] + tools[:, 1] * dir_y[u] + tools[:, 2])

    # visited nodes: a theta bitset (n_words int64) per (i, j) column, columns found by hashing
    n_words = (n_theta + 63) // 64
    col_keys = np.full(1 << 10, _EMPTY, dtype=np.int64)
    col_rows = np.empty(1 << 10, dtype=np.int64)
    bits = np.zeros((1 << 9, n_words), dtype=np.int64)
    val = np.empty(1 << 12)
    score = np.empty(1 << 12)
    key = np.empty(1 << 12, dtype=np.int64)
    pair = np.empty(1 << 12, dtype=np.int64)

    v0, p0 = _clearance_at(
        0.0, 0.0, 0, rot_x, rot_y, radii, gx, gy, gr, gstarts, rho_obj, tools, cap, -1
    )
    n_eval = 1
    row0, n_columns = _column_row(col_keys, col_rows, _column_key(0, 0), 0)
    bits[row0, 0] = 1
    n_heap = 0
    if v0 > 0:
        _heap_push(val, score, key, pair, 0, v0, 0.0, _node_key(0, 0, 0), p0)
        n_heap = 1
    bottleneck = np.inf
    n_pop = 0
    while n_heap > 0:
        v, node, hint = val[0], key[0], pair[0]
        _heap_pop_root(val, score, key, pair, n_heap)
        n_heap -= 1
        n_pop += 1
        bottleneck = min(bottleneck, v)
        i = ((node >> (2 * _KEY_BITS)) & _KEY_MASK) - _KEY_OFFSET
        j = ((node >> _KEY_BITS) & _KEY_MASK) - _KEY_OFFSET
        k = node & _KEY_MASK
        tx, ty = i * step, j * step
        if _escape_score(tx, ty, k, support, dir_x, dir_y, tool_support) >= bottleneck:
            return bottleneck, False, n_pop, n_eval
        if abs(i) + 1 >= _KEY_OFFSET or abs(j) + 1 >= _KEY_OFFSET:
            raise ValueError("grid flood left the indexable range: step too small for the scene")
        if 2 * (n_columns + 9) > col_keys.shape[0]:
            col_keys, col_rows = _grow_columns(col_keys, col_rows)
        if n_columns + 9 > bits.shape[0]:
            grown = np.zeros((2 * bits.shape[0], n_words), dtype=np.int64)
            grown[: bits.shape[0]] = bits
            bits = grown
        for di in range(-1, 2):
            for dj in range(-1, 2):
                row, n_columns = _column_row(
                    col_keys, col_rows, _column_key(i + di, j + dj), n_columns
                )
                for dk in range(-1, 2):
                    kn = k + dk
                    if kn < 0:
                        kn = n_theta - 1
                    elif kn == n_theta:
                        kn = 0
                    flag = np.int64(1) << (kn & 63)
                    if bits[row, kn >> 6] & flag:
                        continue  # seen before (or the popped node itself)
                    bits[row, kn >> 6] |= flag
                    nkey = _node_key(i + di, j + dj, kn)
                    txn, tyn = (i + di) * step, (j + dj) * step
                    vn, pn = _clearance_at(
                        txn,
                        tyn,
                        kn,
                        rot_x,
                        rot_y,
                        radii,
                        gx,
                        gy,
                        gr,
                        gstarts,
                        rho_obj,
                        tools,
                        cap,
                        hint,
                    )
                    n_eval += 1
                    if vn <= 0:
                        continue
                    sn = 0.0
                    if vn >= cap:
                        sn = _escape_score(txn, tyn, kn, support, dir_x, dir_y, tool_support)
                    if n_heap == val.shape[0]:
                        val, score, key, pair = _grow(val), _grow(score), _grow(key), _grow(pair)
                    _heap_push(val, score, key, pair, n_heap, vn, sn, nkey, pn)
                    n_heap += 1
    return 0.0, True, n_pop, n_eval
