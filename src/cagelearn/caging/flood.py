"""The fast grid flood: the reference flood's ``q_cl`` and ``complete_cage``, bit for bit, sooner.

:func:`fast_widest_escape` computes what :func:`cagelearn.caging.grid_reference.
reference_widest_escape` computes (the widest escaping grid path, docs/labelling.md) with the same
node values (the same :func:`_clearance_at` calls, with the same hints), but does less work:

* **Capped nodes in any order.** A node at the cap (value ``== eps_col``, no closest pair) passes
  no hint to its neighbours, so the order in which the reference pops a run of capped nodes
  changes no value and no result (its escape test, ``score >= B``, fires in that run or in none).
  Capped nodes go to a heap of their own (by escape score); the others to a heap by value.
* **Capped nodes without evaluation.** A node whose clearance is proven ``>= eps_col + 2 delta``
  (1-Lipschitz bound from an evaluated neighbour: the clearance changes by at most the largest
  disk-centre displacement, ``h |di, dj| + rho_c 2 pi |dk| / n_theta``) has the reference value
  ``eps_col`` exactly: its evaluation accepts no pair. ``delta`` is far above rounding.
* **Straight escapes.** When the start node is at the cap, rays of the translation grid from it
  are tried first; a ray whose nodes are all proven above the cap and that reaches a node
  passing the escape test proves ``q_cl = eps_col`` (the reference then never pops a node below
  the cap before an escape).
* **Dense visited set** (one theta bitset per column of a growing box) and an escape test skipped
  where a bound proves it fails.

The pop order of nodes below the cap is the reference's (a max-heap by value). Where it is not
unique (two equal values) or a value is off-pattern (a pair at or above the cap), or the box grows
too large, the kernel returns ``ok = False`` and the caller runs the reference kernel.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from cagelearn.caging.grid_kernels import (
    KEY_BITS,
    KEY_MASK,
    KEY_OFFSET,
    _clearance_at,
    _escape_score,
    _grow,
    _node_key,
)
from cagelearn.caging.grid_reference import reference_widest_escape

BOX_START: int = 32
"""Side (grid columns) of the visited box at the start; it doubles towards where the flood goes."""

MAX_BOX_COLUMNS: int = 1 << 22
"""Largest visited box (columns); a flood that needs more runs the reference kernel."""

RAY_BUDGET: int = 48
"""Clearance evaluations spent on straight-escape rays before the flood proper."""

LIFT_STEPS: float = 8.0
"""Lower bounds are sought up to ``eps_col + LIFT_STEPS * step`` (the certified balls' radii)."""

_DELTA_REL: float = 1e-9
"""Certification margin ``delta`` relative to the scene's scale (rounding errors are ~1e-15)."""


HEAP_SHIFT: int = 3
"""The heaps are ``2 ** HEAP_SHIFT``-ary (8): a pop's sift-down takes a third of a binary heap's
levels, each a scan of 8 adjacent children (1.2x on the pops of pockets, docs/labelling.md)."""


@numba.njit(cache=True, nogil=True, inline="always")
def _push(prio, key, aux, n, p, kk, a) -> None:
    """Insert ``(p, kk, a)`` into a max-heap by ``prio`` of ``n`` entries (room for one more)."""
    i = n
    while i > 0:
        parent = (i - 1) >> HEAP_SHIFT
        if prio[parent] >= p:
            break
        prio[i], key[i], aux[i] = prio[parent], key[parent], aux[parent]
        i = parent
    prio[i], key[i], aux[i] = p, kk, a


@numba.njit(cache=True, nogil=True, inline="always")
def _pop(prio, key, aux, n) -> None:
    """Remove the root of a max-heap of ``n`` entries (the caller reads it first)."""
    n -= 1
    p, kk, a = prio[n], key[n], aux[n]
    i = 0
    while True:
        first = (i << HEAP_SHIFT) + 1
        if first >= n:
            break
        child, top = first, prio[first]
        for c in range(first + 1, min(first + (1 << HEAP_SHIFT), n)):
            if prio[c] > top:
                child, top = c, prio[c]
        if top <= p:
            break
        prio[i], key[i], aux[i] = top, key[child], aux[child]
        i = child
    prio[i], key[i], aux[i] = p, kk, a


@numba.njit(cache=True, nogil=True)
def _edge_lengths(step, rho_c, n_theta):
    """Largest disk-centre displacement to each of the 27 neighbours (order di, dj, dk), padded."""
    out = np.empty(27)
    rot = rho_c * 2.0 * math.pi / n_theta
    o = 0
    for di in range(-1, 2):
        for dj in range(-1, 2):
            for dk in range(-1, 2):
                out[o] = (step * math.sqrt(di * di + dj * dj) + rot * abs(dk)) * (1.0 + 1e-9)
                o += 1
    return out


@numba.njit(cache=True, nogil=True)
def _grow_box(bits, i0, j0, ni, nj, n_words, i, j):
    """The visited bitsets re-laid in a box that holds columns ``i +- 1, j +- 1``.

    Returns ``(bits, i0, j0, ni, nj, ok)``; ``ok`` is False when the box would exceed
    :data:`MAX_BOX_COLUMNS` (``bits`` is then unchanged).
    """
    i2, j2, ni2, nj2 = i0, j0, ni, nj
    while i - 1 < i2:
        i2 -= ni2
        ni2 *= 2
    while i + 1 >= i2 + ni2:
        ni2 *= 2
    while j - 1 < j2:
        j2 -= nj2
        nj2 *= 2
    while j + 1 >= j2 + nj2:
        nj2 *= 2
    if ni2 * nj2 > MAX_BOX_COLUMNS:
        return bits, i0, j0, ni, nj, False
    out = np.zeros(ni2 * nj2 * n_words, dtype=np.int64)
    width = nj * n_words
    for a in range(ni):
        dst = ((a + i0 - i2) * nj2 + (j0 - j2)) * n_words
        out[dst : dst + width] = bits[a * width : (a + 1) * width]
    return out, i2, j2, ni2, nj2, True


@numba.njit(cache=True, nogil=True)
def _straight_escape(rot_x, rot_y, radii, gx, gy, gr, gstarts, rho_obj, support, dir_x, dir_y,
                     tool_support, tools, step, cap, lift, delta):
    """Whether a ray of the k = 0 translation grid from the start escapes above the cap.

    Rays go along the escape directions, most open first; each node is proven at clearance
    ``>= cap + 2 delta`` (by an evaluation or inside the ball of the last one). Returns
    ``(escaped, n_evaluated)``.
    """
    n_dir = dir_x.shape[0]
    gap = np.empty(n_dir)
    for u in range(n_dir):
        gap[u] = -(support[0, u] - tool_support[u])
    n_eval = 0
    for u in np.argsort(gap):
        ux, uy = dir_x[u], dir_y[u]
        lead = max(abs(ux), abs(uy))
        ax, ay = ux / lead, uy / lead
        ox, oy, reach2 = 0.0, 0.0, -1.0
        m = 1
        while True:
            i, j = math.floor(m * ax + 0.5), math.floor(m * ay + 0.5)
            if abs(i) + 1 >= KEY_OFFSET or abs(j) + 1 >= KEY_OFFSET:
                break
            tx, ty = i * step, j * step
            if (tx - ox) ** 2 + (ty - oy) ** 2 > reach2:
                if n_eval >= RAY_BUDGET:
                    return False, n_eval
                c, _ = _clearance_at(
                    tx, ty, 0, rot_x, rot_y, radii, gx, gy, gr, gstarts, rho_obj, tools, lift, -1
                )
                n_eval += 1
                if c < cap + 2 * delta:
                    break
                reach = c - cap - 2 * delta
                ox, oy, reach2 = tx, ty, reach * reach
            if _escape_score(tx, ty, 0, support, dir_x, dir_y, tool_support) >= cap:
                return True, n_eval
            m += 1
    return False, n_eval


@numba.njit(cache=True, nogil=True)
def fast_widest_escape(rot_x, rot_y, radii, gx, gy, gr, gstarts, rho_obj, rho_c, support, dir_x,
                       dir_y, tools, step, cap):
    """The reference flood's result, faster (module docstring).

    Returns ``(q_cl, complete_cage, n_popped, n_evaluated, ok)``; when ``ok`` is False the other
    values mean nothing and the caller must run the reference kernel.
    """
    n_theta = rot_x.shape[0]
    n_dir = dir_x.shape[0]
    tool_support = np.empty(n_dir)
    for u in range(n_dir):
        tool_support[u] = np.max(tools[:, 0] * dir_x[u] + tools[:, 1] * dir_y[u] + tools[:, 2])

    v0, p0 = _clearance_at(
        0.0, 0.0, 0, rot_x, rot_y, radii, gx, gy, gr, gstarts, rho_obj, tools, cap, -1
    )
    if v0 <= 0:
        return 0.0, True, 0, 1, True
    if v0 > cap:
        return 0.0, False, 0, 1, False
    if _escape_score(0.0, 0.0, 0, support, dir_x, dir_y, tool_support) >= v0:
        return v0, False, 1, 1, True

    scale = rho_obj + cap + np.max(np.abs(tools))
    delta = _DELTA_REL * scale
    lift = cap + LIFT_STEPS * step
    n_eval = 1
    if v0 == cap:
        escaped, n_ray = _straight_escape(
            rot_x, rot_y, radii, gx, gy, gr, gstarts, rho_obj, support, dir_x, dir_y,
            tool_support, tools, step, cap, lift, delta,
        )  # fmt: skip
        n_eval += n_ray
        if escaped:
            return cap, False, 1, n_eval, True

    edge = _edge_lengths(step, rho_c, n_theta)
    certified = cap + 2 * delta
    near = min(edge[10], edge[12])  # the nearest neighbours: one step in j, or in theta
    # escape-test skip: score <= |t| + best[k], best[k] = max_u (support[k, u] - tool_support[u])
    best = np.full(n_theta, -np.inf)
    for k in range(n_theta):
        for u in range(n_dir):
            best[k] = max(best[k], support[k, u] - tool_support[u])
    slack = delta + 1e-12 * scale

    n_words = (n_theta + 63) // 64
    i0, j0, ni, nj = -(BOX_START // 2), -(BOX_START // 2), BOX_START, BOX_START
    bits = np.zeros(ni * nj * n_words, dtype=np.int64)
    bits[((0 - i0) * nj + (0 - j0)) * n_words] = 1
    # capped nodes: (escape score, key, lower bound on the true clearance)
    c_prio, c_key, c_aux = np.empty(1 << 10), np.empty(1 << 10, dtype=np.int64), np.empty(1 << 10)
    # nodes below the cap: (value, key, closest pair)
    n_prio, n_key, n_aux = np.empty(1 << 10), np.empty(1 << 10, dtype=np.int64), np.empty(1 << 10)
    n_cap, n_low = 0, 0
    # the start node, popped first, passes its closest pair (if any) to its neighbours
    v, node, hint, lower = v0, _node_key(0, 0, 0), p0, -np.inf
    bottleneck = v0
    n_pop = 1
    credit = 1
    while True:
        i = ((node >> (2 * KEY_BITS)) & KEY_MASK) - KEY_OFFSET
        j = ((node >> KEY_BITS) & KEY_MASK) - KEY_OFFSET
        k = node & KEY_MASK
        tx, ty = i * step, j * step
        if (
            hint >= 0
            and n_pop > 1
            and math.sqrt(tx * tx + ty * ty) + best[k] + slack >= bottleneck
            and _escape_score(tx, ty, k, support, dir_x, dir_y, tool_support) >= bottleneck
        ):  # a node below the cap (capped ones carry their escape score)
            return bottleneck, False, n_pop, n_eval, True
        if abs(i) + 1 >= KEY_OFFSET or abs(j) + 1 >= KEY_OFFSET:
            raise ValueError("grid flood left the indexable range: step too small for the scene")
        if i - 1 < i0 or i + 1 >= i0 + ni or j - 1 < j0 or j + 1 >= j0 + nj:
            bits, i0, j0, ni, nj, ok = _grow_box(bits, i0, j0, ni, nj, n_words, i, j)
            if not ok:
                return 0.0, False, n_pop, n_eval, False
        if hint < 0 and lower < certified + edge[0] and (credit > 0 or n_pop % 64 == 0):
            # a lower bound for the neighbours; tried while such bounds keep proving some
            lower, _ = _clearance_at(
                tx, ty, k, rot_x, rot_y, radii, gx, gy, gr, gstarts, rho_obj, tools, lift, -1
            )
            n_eval += 1
            credit = min(credit + 1, 4) if lower - near >= certified else credit - 1
        if n_cap + 27 > c_prio.shape[0]:
            c_prio, c_key, c_aux = _grow(c_prio), _grow(c_key), _grow(c_aux)
        if n_low + 27 > n_prio.shape[0]:
            n_prio, n_key, n_aux = _grow(n_prio), _grow(n_key), _grow(n_aux)
        o = -1
        for di in range(-1, 2):
            for dj in range(-1, 2):
                base = ((i + di - i0) * nj + (j + dj - j0)) * n_words
                for dk in range(-1, 2):
                    o += 1
                    kn = k + dk
                    if kn < 0:
                        kn = n_theta - 1
                    elif kn == n_theta:
                        kn = 0
                    word = base + (kn >> 6)
                    flag = np.int64(1) << (kn & 63)
                    if bits[word] & flag:
                        continue
                    bits[word] |= flag
                    nkey = _node_key(i + di, j + dj, kn)
                    txn, tyn = (i + di) * step, (j + dj) * step
                    if hint < 0 and lower - edge[o] >= certified:
                        # proven clear of the cap: the reference's evaluation returns the cap
                        sn = _escape_score(txn, tyn, kn, support, dir_x, dir_y, tool_support)
                        _push(c_prio, c_key, c_aux, n_cap, sn, nkey, lower - edge[o])
                        n_cap += 1
                        continue
                    vn, pn = _clearance_at(
                        txn, tyn, kn, rot_x, rot_y, radii, gx, gy, gr, gstarts, rho_obj, tools,
                        cap, hint,
                    )  # fmt: skip
                    n_eval += 1
                    if vn <= 0:
                        continue
                    if vn >= cap:
                        if vn > cap or pn != -1:
                            return 0.0, False, n_pop, n_eval, False  # off-pattern value
                        sn = _escape_score(txn, tyn, kn, support, dir_x, dir_y, tool_support)
                        _push(c_prio, c_key, c_aux, n_cap, sn, nkey, -np.inf)
                        n_cap += 1
                    else:
                        _push(n_prio, n_key, n_aux, n_low, vn, nkey, float(pn))
                        n_low += 1
        # the next node: capped nodes first (any order among them), then by value
        if n_cap > 0:
            score, node, lower = c_prio[0], c_key[0], c_aux[0]
            _pop(c_prio, c_key, c_aux, n_cap)
            n_cap -= 1
            v, hint = cap, -1
            n_pop += 1
            bottleneck = min(bottleneck, v)
            if score >= bottleneck:  # a capped node carries its escape score
                return bottleneck, False, n_pop, n_eval, True
        elif n_low > 0:
            v, node, hint = n_prio[0], n_key[0], int(n_aux[0])
            _pop(n_prio, n_key, n_aux, n_low)
            n_low -= 1
            if n_low > 0 and n_prio[0] == v:
                return 0.0, False, n_pop, n_eval, False  # a tie: the reference's order may differ
            lower = -np.inf
            n_pop += 1
            bottleneck = min(bottleneck, v)
        else:
            return 0.0, True, n_pop, n_eval, True


@numba.njit(cache=True, nogil=True)
def widest_escape(rot_x, rot_y, radii, gx, gy, gr, gstarts, rho_obj, rho_c, support, dir_x, dir_y,
                  tools, step, cap):
    """The flood's ``(q_cl, complete_cage, n_popped, n_evaluated)``: fast, else the reference."""
    q, complete, n_pop, n_eval, ok = fast_widest_escape(
        rot_x, rot_y, radii, gx, gy, gr, gstarts, rho_obj, rho_c, support, dir_x, dir_y, tools,
        step, cap,
    )  # fmt: skip
    if ok:
        return q, complete, n_pop, n_eval
    q, complete, n_pop2, n_eval2 = reference_widest_escape(
        rot_x, rot_y, radii, gx, gy, gr, gstarts, rho_obj, support, dir_x, dir_y, tools, step, cap
    )
    return q, complete, n_pop + n_pop2, n_eval + n_eval2


@numba.njit(cache=True, nogil=True)
def widest_escape_batch(rot_x, rot_y, radii, gx, gy, gr, gstarts, rho_obj, rho_c, support, dir_x,
                        dir_y, tools, starts, caps, step):
    """:func:`widest_escape` for configurations ``c`` with tools ``tools[starts[c]:starts[c+1]]``
    (object frame) and cap ``caps[c]`` (> 0). Returns ``q_cl``, ``complete_cage``,
    ``n_popped``, ``n_evaluated`` arrays of shape ``(n,)``."""
    n = caps.shape[0]
    q = np.zeros(n)
    complete = np.zeros(n, dtype=np.bool_)
    n_pop = np.zeros(n, dtype=np.int64)
    n_eval = np.zeros(n, dtype=np.int64)
    for c in range(n):
        q[c], complete[c], n_pop[c], n_eval[c] = widest_escape(
            rot_x, rot_y, radii, gx, gy, gr, gstarts, rho_obj, rho_c, support, dir_x, dir_y,
            tools[starts[c] : starts[c + 1]], step, caps[c],
        )  # fmt: skip
    return q, complete, n_pop, n_eval
