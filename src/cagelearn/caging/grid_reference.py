"""The reference grid flood: the labeller's original kernel, kept unchanged.

:func:`reference_widest_escape` is the flood as first written (hashed theta-bitset columns, one
binary heap ordered by value then escape score). The fast flood (:mod:`cagelearn.caging.flood`)
must return the same ``q_cl`` and ``complete_cage`` bit for bit; it falls back to this kernel
whenever it cannot prove that, and ``tests/test_grid_speed.py`` and ``benchmarks.labeller_speed``
compare the two. Select it with ``GridObject.flood(..., reference=True)`` or
``label(..., reference=True)``.
"""

from __future__ import annotations

import numba
import numpy as np

from cagelearn.caging.grid_kernels import (
    _KEY_BITS,
    _KEY_OFFSET,
    KEY_MASK,
    _clearance_at,
    _column_key,
    _escape_score,
    _grow,
    _node_key,
)

_KEY_MASK = KEY_MASK
_EMPTY = -1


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
def reference_widest_escape(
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
