"""A query seen in ``R`` rotations: rotated disk centres and rotated object images.

Rotation ``r`` turns the query counter-clockwise about the origin by ``angles[r] = 2 pi r / R``.
Images are 256 x 256 object images in the frame of :func:`cagelearn.render.render_object`
(0.25 workspace units per pixel, the origin at the image centre): a query given by its disks is
rendered in each rotation (exact, anti-aliased); a query given only as an image is rotated with
``cv2.warpAffine`` (bilinear).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from cagelearn.geometry import Disks, as_disks
from cagelearn.render import OBJECT_IMAGE_SIZE, render_disks_batch

DEFAULT_ROTATIONS: int = 360
"""Rotations a query is compared in (1 degree apart), as in the paper."""

BINARY_THRESHOLD: float = 0.5
"""Coverage at or above which a pixel belongs to the object in a binary image."""


@dataclass(frozen=True)
class QueryViews:
    """A query in ``R`` rotations.

    Attributes:
        angles: ``(R,)`` radians; view ``r`` is the query turned counter-clockwise by ``angles[r]``.
        points: ``(R, N, 2)`` rotated disk centres, or None for a query given only as an image.
        images: ``(R, S, S)`` float32 rotated object images in [0, 1] (object = 1).
    """

    angles: NDArray[np.float64]
    points: NDArray[np.float64] | None
    images: NDArray[np.float32]


def rotation_angles(n_rotations: int) -> NDArray[np.float64]:
    """``(n_rotations,)`` equally spaced angles ``2 pi r / n_rotations`` in radians."""
    if isinstance(n_rotations, bool) or not isinstance(n_rotations, (int, np.integer)) or (
        n_rotations < 1
    ):
        raise ValueError(f"n_rotations must be an integer >= 1, got {n_rotations!r}")
    return 2 * np.pi * np.arange(int(n_rotations)) / int(n_rotations)


def rotate_points(points: ArrayLike, angles: ArrayLike) -> NDArray[np.float64]:
    """Points ``(N, 2)`` turned counter-clockwise about the origin by each angle: ``(R, N, 2)``."""
    p = np.asarray(points, dtype=np.float64)
    a = np.asarray(angles, dtype=np.float64)
    c, s = np.cos(a)[:, None], np.sin(a)[:, None]
    return np.stack([c * p[:, 0] - s * p[:, 1], s * p[:, 0] + c * p[:, 1]], axis=-1)


def rotate_image(image: ArrayLike, angle: float) -> NDArray[np.float32]:
    """``image`` ``(S, S)`` turned counter-clockwise by ``angle`` radians about its centre
    (bilinear, zero outside), float32."""
    arr = np.asarray(image, dtype=np.float32)
    if arr.ndim != 2 or arr.shape[0] != arr.shape[1]:
        raise ValueError(f"image must be square (S, S), got shape {arr.shape}")
    centre = ((arr.shape[1] - 1) / 2, (arr.shape[0] - 1) / 2)  # pixel centres at integers
    matrix = cv2.getRotationMatrix2D(centre, float(np.degrees(angle)), 1.0)
    return cv2.warpAffine(arr, matrix, arr.shape[::-1], flags=cv2.INTER_LINEAR,
                          borderMode=cv2.BORDER_CONSTANT, borderValue=0.0)


def binarize(images: ArrayLike) -> NDArray[np.bool_]:
    """Binary object images: coverage ``>= BINARY_THRESHOLD`` (same shape as ``images``)."""
    return np.asarray(images) >= BINARY_THRESHOLD


def query_views(
    disks: ArrayLike | None = None,
    image: ArrayLike | None = None,
    n_rotations: int = DEFAULT_ROTATIONS,
    disturb: Callable[[NDArray[np.float32]], NDArray[np.float32]] | None = None,
) -> QueryViews:
    """The views of a query given by its ``disks`` ``(N, 3)`` and/or its object ``image``
    ``(S, S)`` (default: the disks rendered in each rotation at 256 x 256); ``disturb`` maps the
    rotated images ``(R, S, S)`` to disturbed ones (e.g. :mod:`cagelearn.acquisition.noise`)."""
    if disks is None and image is None:
        raise ValueError("a query needs its disks or its image (both are None)")
    angles = rotation_angles(n_rotations)
    points = None
    if disks is not None:
        obj: Disks = as_disks(disks, "query disks")
        points = rotate_points(obj[:, :2], angles)
    if image is None:
        rotated = np.concatenate([points, np.broadcast_to(obj[:, 2:], (len(angles), len(obj), 1))],
                                 axis=-1)
        images = render_disks_batch(rotated, np.full(len(angles), len(obj)), OBJECT_IMAGE_SIZE)
    else:
        images = np.stack([rotate_image(image, a) for a in angles])
    if disturb is not None:
        images = np.ascontiguousarray(disturb(images), dtype=np.float32)
    return QueryViews(angles=angles, points=points, images=images)
