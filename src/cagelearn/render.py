"""Anti-aliased rendering of disk unions onto the square workspace frame.

Frame (docs/conventions.md): an image of ``size x size`` pixels covers
``[-half, half]^2``; pixel ``(row i, col j)`` has its centre at
``x = -half + (j + 0.5) * p``, ``y = half - (i + 0.5) * p`` with ``p = 2 * half / size`` units per
pixel (row 0 at the top). A pixel's value is its coverage ``clip(0.5 - sd / p, 0, 1)``, ``sd`` the
signed distance from the pixel centre to the disk union (``min_i |x - c_i| - r_i``). The grid is
symmetric about the origin, so ``np.rot90`` of an image is the image of the scene rotated by 90°.

Each disk is drawn only over its own pixel patch (bounding box plus one pixel) and pixels keep the
largest coverage: coverage is monotone in ``sd``, so the largest per-disk coverage is the coverage
of the union. Disks reaching outside the frame are clipped to it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from cagelearn.geometry import WORKSPACE_HALF, as_disks
from cagelearn.tools import ToolKind

NETWORK_INPUT_SIZE: int = 64
"""Side of the network input image in pixels (1 workspace unit per pixel)."""

OBJECT_IMAGE_SIZE: int = 256
"""Side of the VAE's object image in pixels (0.25 workspace units per pixel)."""


@numba.njit(cache=True, nogil=True)
def _draw_disk(image, x, y, r, half, pixel):  # pragma: no cover - compiled
    """Raise ``image`` (size, size) to the coverage of the disk ``(x, y, r)`` in its patch."""
    size = image.shape[0]
    reach = r + pixel  # coverage is zero beyond r + pixel / 2; one more half pixel of margin
    # pixel-centre index u = (x + half) / pixel - 0.5 for columns, (half - y) / pixel - 0.5 for rows
    j0 = max(np.floor((x - reach + half) / pixel - 0.5), 0.0)
    j1 = min(np.ceil((x + reach + half) / pixel - 0.5), size - 1.0)
    i0 = max(np.floor((half - y - reach) / pixel - 0.5), 0.0)
    i1 = min(np.ceil((half - y + reach) / pixel - 0.5), size - 1.0)
    if j0 > j1 or i0 > i1:
        return
    centre = 0.5 * size
    for i in range(int(i0), int(i1) + 1):
        dy = (centre - i - 0.5) * pixel - y
        for j in range(int(j0), int(j1) + 1):
            dx = (j + 0.5 - centre) * pixel - x
            cover = 0.5 - (np.sqrt(dx * dx + dy * dy) - r) / pixel
            if cover > 0.0:
                value = np.float32(min(cover, 1.0))
                if value > image[i, j]:
                    image[i, j] = value


@numba.njit(cache=True, nogil=True)
def _render_one(disks, count, image, half):  # pragma: no cover - compiled
    """Draw the first ``count`` disks of ``disks`` (M, 3) into ``image`` (size, size)."""
    pixel = 2.0 * half / image.shape[0]
    for k in range(count):
        _draw_disk(image, disks[k, 0], disks[k, 1], disks[k, 2], half, pixel)


@numba.njit(cache=True, parallel=True)
def _render_batch_parallel(disks, counts, images, half):  # pragma: no cover - compiled
    """Draw scene ``b``'s first ``counts[b]`` disks of ``disks[b]`` into ``images[b]``."""
    for b in numba.prange(disks.shape[0]):
        _render_one(disks[b], counts[b], images[b], half)


@numba.njit(cache=True, nogil=True)
def _render_batch_serial(disks, counts, images, half):  # pragma: no cover - compiled
    """:func:`_render_batch_parallel` on the calling thread only (safe in forked processes)."""
    for b in range(disks.shape[0]):
        _render_one(disks[b], counts[b], images[b], half)


def _check_frame(size: int, half: float) -> None:
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or size < 1:
        raise ValueError(f"size must be a positive integer, got {size!r}")
    if not (np.isfinite(half) and half > 0):
        raise ValueError(f"half must be a finite number > 0, got {half!r}")


def render_disks(
    disks: ArrayLike, size: int = NETWORK_INPUT_SIZE, half: float = WORKSPACE_HALF
) -> NDArray[np.float32]:
    """Coverage image ``(size, size)`` float32 in [0, 1] of the union of ``disks`` (N, 3).

    ``disks`` may be empty (a blank image). The image spans ``[-half, half]^2`` workspace units.
    """
    _check_frame(size, half)
    arr = as_disks(disks, "disks", allow_empty=True)
    image = np.zeros((size, size), dtype=np.float32)
    _render_one(arr, arr.shape[0], image, float(half))
    return image


def render_disks_batch(
    disks: ArrayLike,
    counts: ArrayLike,
    size: int = NETWORK_INPUT_SIZE,
    half: float = WORKSPACE_HALF,
    parallel: bool = False,
) -> NDArray[np.float32]:
    """Coverage images ``(B, size, size)`` float32 of ``B`` disk unions.

    ``disks`` is ``(B, M_max, 3)`` (x, y, r); scene ``b`` uses its first ``counts[b]`` rows, the
    rest is padding and is ignored. ``parallel=True`` spreads the scenes over numba's threads:
    worth it only for large batches on idle cores (on a busy machine the serial kernel is
    faster), and never in a process forked after a parallel call (DataLoader workers,
    multiprocessing pools): numba's GNU-OpenMP layer aborts such a child.
    """
    _check_frame(size, half)
    arr = np.ascontiguousarray(disks, dtype=np.float64)
    if arr.ndim != 3 or arr.shape[2] != 3:
        raise ValueError(f"disks must have shape (B, M_max, 3); got shape {arr.shape}")
    n = np.ascontiguousarray(counts, dtype=np.int64)
    if n.shape != (arr.shape[0],):
        raise ValueError(f"counts must have shape ({arr.shape[0]},); got shape {n.shape}")
    if n.size and (n.min() < 0 or n.max() > arr.shape[1]):
        raise ValueError(f"counts must lie in [0, {arr.shape[1]}]; got [{n.min()}, {n.max()}]")
    used = np.arange(arr.shape[1])[None, :] < n[:, None]
    if not np.all(np.isfinite(arr[used])):
        raise ValueError("disks holds non-finite values")
    if np.any(arr[used][:, 2] <= 0):
        raise ValueError("disks has a radius <= 0 among the used rows")
    images = np.zeros((arr.shape[0], size, size), dtype=np.float32)
    kernel = _render_batch_parallel if parallel else _render_batch_serial
    kernel(arr, n, images, float(half))
    return images


def render_scene(
    object_disks: ArrayLike, tool_disks: ArrayLike, size: int = NETWORK_INPUT_SIZE
) -> NDArray[np.float32]:
    """Network input ``(2, size, size)`` float32: channel 0 the object, channel 1 the tools."""
    return np.stack([render_disks(object_disks, size), render_disks(tool_disks, size)], axis=0)


def render_object(object_disks: ArrayLike, size: int = OBJECT_IMAGE_SIZE) -> NDArray[np.float32]:
    """Object image ``(size, size)`` float32 for the VAE, same frame (0.25 units/px at 256)."""
    return render_disks(object_disks, size)


def padded_tool_disks(
    kinds: Sequence[ToolKind], kind_ids: ArrayLike, poses: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """All tool disks of ``B`` configurations, packed for :func:`render_disks_batch`.

    ``kind_ids`` (B, T) index ``kinds`` (negative = no tool); ``poses`` (B, T, 3) hold
    ``x, y, theta``. Returns ``disks`` (B, T * n_max, 3) with each scene's disks first (in tool
    order, as :func:`cagelearn.tools.tools_to_disks` lists them) and ``counts`` (B,).
    """
    ids = np.asarray(kind_ids, dtype=np.int64)
    p = np.asarray(poses, dtype=np.float64)
    if ids.ndim != 2 or p.shape != (*ids.shape, 3):
        raise ValueError(
            f"kind_ids must be (B, T) and poses (B, T, 3); got {ids.shape} and {p.shape}"
        )
    if ids.size and ids.max() >= len(kinds):
        raise ValueError(f"kind id {ids.max()} out of range for {len(kinds)} tool kinds")
    n_max = max(kind.n_disks for kind in kinds)
    offsets = np.zeros((len(kinds), n_max))  # disk offsets along each kind's axis
    radii = np.zeros((len(kinds), n_max))  # 0 marks a missing disk
    for k, kind in enumerate(kinds):
        local = kind.local_disks()
        offsets[k, : kind.n_disks] = local[:, 0]
        radii[k, : kind.n_disks] = local[:, 2]
    safe = np.maximum(ids, 0)
    along = offsets[safe]  # (B, T, n_max)
    x = p[..., 0, None] + np.cos(p[..., 2, None]) * along
    y = p[..., 1, None] + np.sin(p[..., 2, None]) * along
    r = np.where(ids[..., None] >= 0, radii[safe], 0.0)
    flat = np.stack([x, y, r], axis=-1).reshape(ids.shape[0], -1, 3)
    present = flat[..., 2] > 0
    order = np.argsort(~present, axis=1, kind="stable")
    return np.take_along_axis(flat, order[..., None], axis=1), present.sum(axis=1)


def render_tools_batch(
    kinds: Sequence[ToolKind],
    kind_ids: ArrayLike,
    poses: ArrayLike,
    size: int = NETWORK_INPUT_SIZE,
    parallel: bool = False,
) -> NDArray[np.float32]:
    """Tool channels ``(B, size, size)`` float32 of ``B`` configurations (see padded_tool_disks
    and, for ``parallel``, render_disks_batch)."""
    disks, counts = padded_tool_disks(kinds, kind_ids, poses)
    return render_disks_batch(disks, counts, size, parallel=parallel)
