"""Disturbing query images (paper Sec. 9.2, Table 3): salt-and-pepper noise, Gaussian blur.

Both act on float32 object images ``(B, S, S)`` in [0, 1] and return new ones.
"""

from __future__ import annotations

from collections.abc import Callable

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

Disturbance = Callable[[NDArray[np.float32]], NDArray[np.float32]]


def opencv_sigma(ksize: int) -> float:
    """The standard deviation OpenCV's ``GaussianBlur`` uses for a ``ksize`` kernel given
    ``sigma = 0``: ``0.3 * ((ksize - 1) * 0.5 - 1) + 0.8`` (pixels)."""
    return 0.3 * ((ksize - 1) * 0.5 - 1) + 0.8


def salt_and_pepper(images: ArrayLike, amount: float, rng: np.random.Generator
                    ) -> NDArray[np.float32]:
    """A fraction ``amount`` of the pixels of ``images``, drawn independently, set to 1 (salt)
    or 0 (pepper) with equal probability."""
    if not 0 <= amount <= 1:
        raise ValueError(f"salt-and-pepper amount must lie in [0, 1], got {amount!r}")
    out = np.array(images, dtype=np.float32, copy=True)
    hit = rng.random(out.shape) < amount
    out[hit] = (rng.random(int(hit.sum())) < 0.5).astype(np.float32)
    return out


def gaussian_blur(images: ArrayLike, ksize: int) -> NDArray[np.float32]:
    """Each image blurred by ``cv2.GaussianBlur`` with a ``ksize x ksize`` kernel (odd) and
    OpenCV's own sigma (:func:`opencv_sigma`), zero outside the image."""
    if isinstance(ksize, bool) or not isinstance(ksize, (int, np.integer)) or ksize < 1 or (
        ksize % 2 == 0
    ):
        raise ValueError(f"blur kernel size must be an odd integer >= 1, got {ksize!r}")
    arr = np.asarray(images, dtype=np.float32)
    k = int(ksize)
    return np.stack([cv2.GaussianBlur(im, (k, k), 0, borderType=cv2.BORDER_CONSTANT)
                     for im in arr])


def disturbance(kind: str, level: float, rng: np.random.Generator) -> Disturbance | None:
    """The disturbance ``kind`` (``"none"``, ``"salt_pepper"`` with amount ``level``, ``"blur"``
    with kernel size ``level``) as a function of images."""
    if kind == "none":
        return None
    if kind == "salt_pepper":
        return lambda images: salt_and_pepper(images, float(level), rng)
    if kind == "blur":
        if float(level) != int(level):
            raise ValueError(f"blur kernel size must be an odd integer, got {level!r}")
        return lambda images: gaussian_blur(images, int(level))
    raise ValueError(f"unknown disturbance {kind!r}; choose 'none', 'salt_pepper' or 'blur'")
