"""Shape distances for cage acquisition (paper Sec. 8.4.1-8.4.3), one pair or all at once.

* Hausdorff on disk centres (radii ignored, as in the paper), workspace units; the exact
  early-break algorithm of Taha & Hanbury (the paper's [38]) in numba.
* Hamming on mean-subtracted binary images ``b`` (``N`` pixels, area fraction ``m``):
  ``d = ||(b_q - m_q) - (b_k - m_k)||^2 / N = XOR(b_q, b_k) / N - (m_q - m_k)^2``, the
  fraction of differing pixels less the squared difference in area fraction (the mean
  subtraction discounts a pure difference in size). The all-pairs form needs only the dot
  products of the images on the pixels any known object covers, one matrix product.
* Euclidean distance between latent codes (the VAE's posterior means).

Each ``*_matrix`` function compares ``R`` rotated views of a query with ``K`` known objects
and returns an ``(R, K)`` float64 matrix.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray


@numba.njit(cache=True, nogil=True)
def _directed_sq(a, na, b, nb):  # pragma: no cover - compiled
    """max over a[:na] of min over b[:nb] of squared distance, with early break."""
    cmax = 0.0
    for i in range(na):
        cmin = np.inf
        ax, ay = a[i, 0], a[i, 1]
        for j in range(nb):
            dx = ax - b[j, 0]
            dy = ay - b[j, 1]
            d = dx * dx + dy * dy
            if d < cmax:  # this point cannot raise the maximum: stop early
                cmin = d
                break
            if d < cmin:
                cmin = d
        if cmin > cmax:
            cmax = cmin
    return cmax


@numba.njit(cache=True, nogil=True)
def _hausdorff(a, na, b, nb):  # pragma: no cover - compiled
    return np.sqrt(max(_directed_sq(a, na, b, nb), _directed_sq(b, nb, a, na)))


@numba.njit(cache=True, parallel=True)
def _hausdorff_matrix(q, nq, k, nk, out):  # pragma: no cover - compiled
    n_r, n_k = out.shape
    for idx in numba.prange(n_r * n_k):
        r = idx // n_k
        j = idx - r * n_k
        out[r, j] = _hausdorff(q[r], nq, k[j], nk[j])


def _points(points: ArrayLike, name: str) -> NDArray[np.float64]:
    p = np.ascontiguousarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] == 0:
        raise ValueError(f"{name} must have shape (N, 2) with N >= 1, got {p.shape}")
    return p


def hausdorff_distance(a: ArrayLike, b: ArrayLike) -> float:
    """Hausdorff distance between point sets ``a`` ``(N, 2)`` and ``b`` ``(M, 2)``."""
    pa, pb = _points(a, "a"), _points(b, "b")
    return float(_hausdorff(pa, pa.shape[0], pb, pb.shape[0]))


class HausdorffIndex:
    """Known point sets (disk centres ``(M_k, 2)``), padded and shuffled once (a random order
    makes the early break effective); :meth:`distances` compares query views with all."""

    def __init__(self, known_points: list[ArrayLike], seed: int = 0) -> None:
        if not known_points:
            raise ValueError("known_points is empty: at least one known object is needed")
        rng = np.random.default_rng(seed)
        sets = [rng.permutation(_points(p, f"known_points[{k}]")) for k, p in
                enumerate(known_points)]
        self.counts = np.array([len(s) for s in sets], dtype=np.int64)
        self.points = np.zeros((len(sets), int(self.counts.max()), 2))
        for k, s in enumerate(sets):
            self.points[k, : len(s)] = s
        self._order_seed = seed

    def __len__(self) -> int:
        return len(self.counts)

    def distances(self, views: ArrayLike) -> NDArray[np.float64]:
        """``(R, K)`` Hausdorff distances of query views ``(R, N, 2)`` to the known sets."""
        q = np.asarray(views, dtype=np.float64)
        if q.ndim != 3 or q.shape[2] != 2 or q.shape[1] == 0:
            raise ValueError(f"views must have shape (R, N, 2) with N >= 1, got {q.shape}")
        order = np.random.default_rng(self._order_seed + 1).permutation(q.shape[1])
        q = np.ascontiguousarray(q[:, order])
        out = np.empty((q.shape[0], len(self)))
        _hausdorff_matrix(q, q.shape[1], self.points, self.counts, out)
        return out


def _binary(images: ArrayLike, name: str, ndim: int) -> NDArray[np.bool_]:
    arr = np.asarray(images)
    if arr.dtype != np.bool_ or arr.ndim != ndim:
        raise ValueError(f"{name} must be a boolean array with {ndim} dimensions, got "
                         f"{arr.dtype} {arr.shape} (see cagelearn.acquisition.views.binarize)")
    return arr


def _row_counts(flat: NDArray[np.bool_]) -> NDArray[np.float64]:
    """True entries per row of a boolean ``(n, N)`` array. For ``N`` a multiple of 8 each byte
    is 0 or 1, so the popcount of the row's 64-bit words counts them (a few times faster)."""
    if flat.shape[1] % 8:
        return np.count_nonzero(flat, axis=1).astype(np.float64)
    return np.bitwise_count(np.ascontiguousarray(flat).view(np.uint64)).sum(axis=1).astype(
        np.float64)


def hamming_distance(a: ArrayLike, b: ArrayLike) -> float:
    """Hamming distance of two mean-subtracted binary images ``(H, W)`` (module docstring)."""
    pa, pb = _binary(a, "a", 2), _binary(b, "b", 2)
    if pa.shape != pb.shape:
        raise ValueError(f"images differ in shape: {pa.shape} and {pb.shape}")
    n = pa.size
    xor = np.count_nonzero(pa ^ pb)
    dm = (np.count_nonzero(pa) - np.count_nonzero(pb)) / n
    return float(xor / n - dm * dm)


class HammingIndex:
    """Known binary images ``(K, H, W)`` restricted to the pixels any of them covers;
    :meth:`distances` compares query views with all of them in one matrix product."""

    def __init__(self, known_images: ArrayLike) -> None:
        known = _binary(known_images, "known_images", 3)
        if known.shape[0] == 0:
            raise ValueError("known_images is empty: at least one known object is needed")
        self.shape = known.shape[1:]
        flat = known.reshape(known.shape[0], -1)
        self.support = np.flatnonzero(flat.any(axis=0))
        self.known = np.ascontiguousarray(flat[:, self.support], dtype=np.float32)  # (K, P)
        self.areas = _row_counts(flat)  # (K,) pixels

    def __len__(self) -> int:
        return self.known.shape[0]

    def distances(self, views: ArrayLike) -> NDArray[np.float64]:
        """``(R, K)`` Hamming distances of binary query views ``(R, H, W)``."""
        q = _binary(views, "views", 3)
        if q.shape[1:] != self.shape:
            raise ValueError(f"views must have images of shape {self.shape}, got {q.shape[1:]}")
        flat = q.reshape(q.shape[0], -1)
        n = flat.shape[1]
        areas = _row_counts(flat)
        inside = flat[:, self.support].astype(np.float32)  # (R, P)
        dots = (inside @ self.known.T).astype(np.float64)  # exact: sums of 0/1 below 2**24
        xor = areas[:, None] + self.areas[None, :] - 2 * dots
        dm = (areas[:, None] - self.areas[None, :]) / n
        return xor / n - dm * dm


def latent_matrix(views: ArrayLike, known: ArrayLike) -> NDArray[np.float64]:
    """``(R, K)`` Euclidean distances between latent codes ``(R, D)`` and ``(K, D)``."""
    q = np.asarray(views, dtype=np.float64)
    k = np.asarray(known, dtype=np.float64)
    if q.ndim != 2 or k.ndim != 2 or q.shape[1] != k.shape[1]:
        raise ValueError(f"codes must be (R, D) and (K, D), got {q.shape} and {k.shape}")
    sq = (q * q).sum(1)[:, None] + (k * k).sum(1)[None, :] - 2 * q @ k.T
    return np.sqrt(np.maximum(sq, 0.0))
