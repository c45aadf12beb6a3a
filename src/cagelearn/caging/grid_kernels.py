"""Numba primitives shared by the grid floods: node keys, exact node clearance, escape score.

Both floods (the reference :mod:`cagelearn.caging.grid_reference` and the fast
:mod:`cagelearn.caging.flood`) evaluate node values with :func:`_clearance_at` and the escape test
with :func:`_escape_score`, so their values are the same floats.
"""

from __future__ import annotations

import math

import numba
import numpy as np

KEY_BITS = 20  # bits per node index field: i and j in [-2^19, 2^19), k < 2^20
KEY_OFFSET = 1 << (KEY_BITS - 1)
KEY_MASK = (1 << KEY_BITS) - 1
_KEY_BITS, _KEY_OFFSET = KEY_BITS, KEY_OFFSET


@numba.njit(cache=True, nogil=True, inline="always")
def _column_key(i: int, j: int) -> int:
    return ((i + _KEY_OFFSET) << _KEY_BITS) | (j + _KEY_OFFSET)


@numba.njit(cache=True, nogil=True, inline="always")
def _node_key(i: int, j: int, k: int) -> int:
    return (_column_key(i, j) << _KEY_BITS) | k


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

